"""The dashboard's web server: a bus reader thread, a tornado app, a websocket that pushes what is new.

    rig dashboard --interface remote --channel ws://127.0.0.1:54701/ [--port 8050]

One thread receives every frame from the bus (any python-can interface) into a
:class:`~rig.dashboard.live_state.LiveState`; tornado serves the page (``/``), its static files
(uPlot, vendored, so no page needs the internet), ``/api/state`` (the whole state as JSON, for scripts)
and ``/ws``, where each connected page gets the new samples ``update_hz`` times a second. The page
draws each update when it arrives and measures its own update rate and frame-to-screen latency
(``window.dashboard`` in the page; shown in its header).

The server listens on 127.0.0.1 unless told otherwise. SIGINT and SIGTERM stop it cleanly (exit 0).
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tornado.httpserver
import tornado.ioloop
import tornado.web
import tornado.websocket
from tornado.netutil import bind_sockets

from common.stop import StopFlag
from dbc.bus.config import BusConfig, close_bus, open_bus
from dbc.contract import Contract
from rig.dashboard import READY_PREFIX
from rig.dashboard.live_state import LiveState

STATIC = Path(__file__).with_name("static")


@dataclass(frozen=True)
class DashboardOptions:
    host: str = "127.0.0.1"
    port: int = 8050
    """TCP port of the page (0 = any free port, printed in the ready line)."""
    update_hz: float = 12.5
    """How often each page gets the new samples (the page redraws on each)."""
    window_s: float = 30.0
    """Seconds of history the page shows and the server keeps."""


class BusReader(threading.Thread):
    """Receives every frame into the state; the lock is held only while one frame is fed."""

    def __init__(self, cfg: BusConfig, state: LiveState, lock: threading.Lock) -> None:
        super().__init__(name="dashboard-bus", daemon=True)
        self.bus = open_bus(cfg, reconnect=cfg.interface == "remote")
        self.state, self.lock = state, lock
        self.stop_event = threading.Event()

    def run(self) -> None:
        while not self.stop_event.is_set():
            try:
                msg = self.bus.recv(0.1)
            except Exception:  # a bus that fails keeps the page up; the reconnecting bus retries
                time.sleep(0.1)
                continue
            if msg is None:
                continue
            now = time.time()
            origin = msg.timestamp if msg.timestamp and abs(now - msg.timestamp) < 1.0 else now  # sender's stamp
            with self.lock:
                self.state.feed(time.monotonic(), msg.arbitration_id, bytes(msg.data), extended=msg.is_extended_id,
                                error=msg.is_error_frame, wall_s=origin)

    def stop(self) -> None:
        self.stop_event.set()
        self.join(2.0)
        close_bus(self.bus)


def page_config(contract: Contract, opt: DashboardOptions, bus: str) -> dict[str, Any]:
    """What the page needs before the first update: the DBC's signals with units, the window, the rate."""
    signals = [{"name": s.name, "unit": s.unit, "message": m.name} for m in contract for s in m.signals]
    return {"signals": signals, "window_s": opt.window_s, "update_hz": opt.update_hz, "bus": bus,
            "rate_hz": contract.cycle_rate_hz, "bitrate": contract.bitrate}


class _Index(tornado.web.RequestHandler):
    def initialize(self, config: dict[str, Any]) -> None:
        self.config = config

    def get(self) -> None:
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        self.set_header("Content-Type", "text/html; charset=utf-8")
        self.set_header("Cache-Control", "no-store")
        self.write(html.replace("/*CONFIG*/null", json.dumps(self.config)))


class _State(tornado.web.RequestHandler):
    def initialize(self, hub: _Clients) -> None:
        self.hub = hub

    def get(self) -> None:
        self.set_header("Content-Type", "application/json")
        self.write(json.dumps(self.hub.snapshot()))


class _Socket(tornado.websocket.WebSocketHandler):
    def initialize(self, hub: _Clients) -> None:
        self.hub = hub
        self.seen: dict[str, int] = {}

    def check_origin(self, origin: str) -> bool:  # the page is served by this server only
        return origin.startswith(("http://127.0.0.1", "http://localhost", f"http://{self.request.host}"))

    def open(self) -> None:
        self.set_nodelay(True)  # one small update every 50 ms: no Nagle delay on top
        self.hub.clients.add(self)

    def on_close(self) -> None:
        self.hub.clients.discard(self)


class _Clients:
    """The connected pages and the periodic push."""

    def __init__(self, state: LiveState, lock: threading.Lock) -> None:
        self.state, self.lock = state, lock
        self.clients: set[_Socket] = set()
        self.pushes = 0

    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            return self.state.delta({})

    def push(self) -> None:
        for client in list(self.clients):
            with self.lock:
                update = self.state.delta(client.seen)
            update["server_ms"] = time.time() * 1000.0
            try:
                client.write_message(json.dumps(update, separators=(",", ":")))
            except tornado.websocket.WebSocketClosedError:
                self.clients.discard(client)
        self.pushes += 1


def serve_dashboard(cfg: BusConfig, contract: Contract, opt: DashboardOptions, ready=print) -> int:
    """Run until SIGINT/SIGTERM; ``ready(line)`` gets ``dashboard on http://HOST:PORT/`` once it listens."""
    state, lock = LiveState(contract, opt.window_s), threading.Lock()
    reader = BusReader(cfg, state, lock)
    clients = _Clients(state, lock)
    config = page_config(contract, opt, cfg.describe())
    app = tornado.web.Application([
        (r"/", _Index, {"config": config}),
        (r"/api/state", _State, {"hub": clients}),
        (r"/ws", _Socket, {"hub": clients}),
        (r"/static/(.*)", tornado.web.StaticFileHandler, {"path": str(STATIC)}),
    ])
    sockets = bind_sockets(opt.port, address=opt.host)
    port = sockets[0].getsockname()[1]

    stop = StopFlag().install()  # SIGINT/SIGTERM set a flag the loop polls, as in every node

    async def main() -> None:
        server = tornado.httpserver.HTTPServer(app)
        server.add_sockets(sockets)
        periodic = tornado.ioloop.PeriodicCallback(clients.push, 1000.0 / opt.update_hz)
        periodic.start()
        reader.start()
        ready(f"{READY_PREFIX}http://{opt.host}:{port}/ (bus {cfg.describe()})")
        while not stop():
            await asyncio.sleep(0.1)
        StopFlag.ignore_further()  # stopping: a second signal (the launcher's SIGTERM after a Ctrl-C) must not kill
        periodic.stop()
        server.stop()
        for c in list(clients.clients):
            c.close()

    try:
        asyncio.run(main())
    finally:
        reader.stop()
    return 0
