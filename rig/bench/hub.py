"""The default bus between processes: a python-can-remote hub on 127.0.0.1.

Why this and not vcan or multicast: it needs no root and no kernel module, runs on Linux, macOS and
Windows, and is lossless and ordered (TCP). Nodes join it with ``--interface remote --channel URL``.

How it behaves (verified by tests/test_hub.py with can_remote's own client and tests/test_hub_relay.py
with the nodes' client): it speaks python-can-remote's protocol (its HTTP server and trace page are
can_remote's), but relays frames itself (:mod:`rig.bench.relay`): a frame a client sends is written to
every *other* client exactly once, and not back to its sender (unless the client asked for
``receive_own_messages``). Frames from one sender arrive at each receiver in the order sent; frames of
two concurrent senders may interleave differently at different receivers. Timestamps are the hub's wall
clock at the moment it relayed the frame. Two hubs never share frames. On loopback a step's 9 frames
out and 3 back travel in 0.36 ms p50 (``benchmarks/hub_transport.py``; can_remote's own server took
2.4 ms, passing every frame through a per-client virtual bus and thread).

When the hub closes, its clients' connections are closed too; a client's ``recv`` then raises
``can_remote.websocket.WebsocketClosed`` (not a ``can.CanError``) or an ``OSError``. The nodes open
the bus with ``open_bus(cfg, reconnect=True)`` (:class:`dbc.bus.reconnecting.ReconnectingBus`), so they
report that and reconnect once a hub listens on the same port again, which a restarted hub can do at
once (SO_REUSEADDR).

can_remote logs at INFO/DEBUG and can print tracebacks of dropped connections; this module keeps all
of that off stderr unless the application configures logging itself.

    python -m rig.bench.hub --port 0        serve until SIGINT/SIGTERM (what ``rig bus`` runs)
"""

from __future__ import annotations

import argparse
import http.client
import ipaddress
import itertools
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from types import TracebackType
from urllib.parse import urlparse

import can_remote

from common.cli import OneLineArgumentParser
from common.sched_slice import request_short_slice
from dbc.bus.config import BusConfigError
from rig.bench.relay import RelayServer

DEFAULT_PORT = can_remote.DEFAULT_PORT  # 54701
READY_PREFIX = "hub listening on "

_log = logging.getLogger(__name__)
# A NullHandler stops logging's last-resort handler from printing can_remote's warnings and
# "logger.exception" tracebacks on stderr; an application that configures logging still sees them.
logging.getLogger("can_remote").addHandler(logging.NullHandler())
_hub_numbers = itertools.count(1)


class HubError(BusConfigError):
    """The hub cannot listen, or no hub answers; one line for the user.

    A bus error like any other, so a command that already reports :class:`BusConfigError` (and the
    ``dbc`` package's ``DbcError``) in one line reports this one too.
    """


def tcp_port(text: str) -> int:
    """argparse type: a TCP port number 0-65535 (0 = any free port)."""
    try:
        port = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a port number") from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be within 0-65535, got {port}")
    return port


def _is_wildcard(host: str) -> bool:
    """'' or an unspecified address (all interfaces): not an address a client can connect to."""
    if not host:
        return True
    try:
        return ipaddress.ip_address(host).is_unspecified
    except ValueError:
        return False


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and 'localhost': addresses other machines cannot reach."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Hub:
    """A python-can-remote hub serving one private virtual channel from a background thread.

    ``port=0`` picks a free port (read it from :attr:`port`). A host other than loopback makes the
    bus reachable from other machines; a warning line says so on stderr.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, *, channel: str | None = None) -> None:
        self.host = host
        self.channel = channel or f"rig-hub-{os.getpid()}-{next(_hub_numbers)}"
        if not is_loopback(host):
            print(f"warning: the hub listens on {host} and is reachable from other machines; "
                  "anyone who can connect can send frames on this bus", file=sys.stderr, flush=True)
        try:
            self._server = RelayServer(host, port, self.channel)
        except OSError as exc:
            raise HubError(f"cannot listen on {host}:{port} ({exc.strerror or exc}); "
                           "choose another --port, or 0 for a free one") from exc
        self._closed = False
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.05},
                                        name=f"hub-{self.channel}", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        """The TCP port actually listened on."""
        return int(self._server.server_port)

    @property
    def url(self) -> str:
        """What clients pass as ``--channel``; a wildcard host is reached through 127.0.0.1."""
        return f"ws://{'127.0.0.1' if _is_wildcard(self.host) else self.host}:{self.port}/"

    @property
    def client_count(self) -> int:
        """Connected clients (each with its own virtual bus inside the hub)."""
        return len(self._server.relay_clients)

    def close(self) -> None:
        """Stop accepting, close every client connection, release the port. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._server.shutdown()
        self._server.server_close()
        self._server.close_clients()  # a CLOSE frame each, then their sockets shut (their threads end)
        self._thread.join(timeout=2.0)

    def __enter__(self) -> Hub:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def _probe(url: str, timeout_s: float) -> bool:
    """One HTTP request to the hub's web server: any answer means it accepts and serves connections."""
    parsed = urlparse(url if "://" in url else "ws://" + url)
    host, port = parsed.hostname or "127.0.0.1", parsed.port or DEFAULT_PORT
    conn = http.client.HTTPConnection(host, port, timeout=timeout_s)
    try:
        conn.request("GET", "/rig-hub-probe")  # a 404, so the server reads no file
        conn.getresponse().read()
        return True
    except (OSError, http.client.HTTPException):
        return False
    finally:
        conn.close()


def wait_for_hub(url: str, timeout_s: float = 5.0) -> None:
    """Poll until the hub at ``url`` answers, for launchers that start it as a process."""
    deadline = time.monotonic() + timeout_s
    while True:
        remaining = deadline - time.monotonic()
        if _probe(url, max(0.05, min(1.0, remaining))):
            return
        if remaining <= 0:
            raise HubError(f"no hub answers at {url} after {timeout_s:g} s; start one with 'rig bus' or check the URL")
        time.sleep(min(0.05, max(0.0, remaining)))


def serve(host: str = "127.0.0.1", port: int = DEFAULT_PORT, ready_line: bool = True) -> int:
    """Run a hub until SIGINT or SIGTERM; print ``hub listening on URL`` once clients can connect."""
    request_short_slice()  # before any thread: the relay threads inherit it (common.sched_slice)
    stop = threading.Event()

    def _on_signal(_signum: int, _frame: object) -> None:
        stop.set()

    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with Hub(host, port) as hub:
            if ready_line:
                print(f"{READY_PREFIX}{hub.url}", flush=True)
            while not stop.wait(0.2):
                pass
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rig.bench.hub``: the blocking hub behind ``rig bus``."""
    parser = OneLineArgumentParser(prog="rig bus", description="Serve the CAN hub that the plant, the ECU "
                                     "and the logger join with --interface remote --channel URL.")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to listen on (default 127.0.0.1; anything else is reachable from other "
                             "machines)")
    parser.add_argument("--port", type=tcp_port, default=DEFAULT_PORT,
                        help=f"TCP port (default {DEFAULT_PORT}; 0 picks a free one, read it from the ready line)")
    args = parser.parse_args(argv)
    try:
        return serve(args.host, args.port)
    except HubError as exc:
        print(f"rig bus: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
