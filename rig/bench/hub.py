"""The default bus between processes: a python-can-remote hub on 127.0.0.1.

Why this and not vcan or multicast: it needs no root and no kernel module, runs on Linux, macOS and
Windows, and is lossless and ordered (TCP). Nodes join it with ``--interface remote --channel URL``.

How it behaves (verified by tests/test_hub.py, from can_remote 0.3.0's server): every websocket
client gets its own ``virtual`` bus instance on one channel name private to this hub, inside the hub
process. A frame a client sends is therefore delivered to every *other* client exactly once, and not
back to its sender (``receive_own_messages`` stays False unless the client asks for it). Frames from
one sender arrive at each receiver in the order sent; frames of two concurrent senders may interleave
differently at different receivers. Timestamps are the hub's wall clock at the moment it relayed the
frame. Two hubs never share frames, because each uses its own channel name. On loopback a frame
travels sender -> hub -> receiver in a fraction of a millisecond (round trip A -> B -> A measured at
0.1-0.6 ms p50 depending on how idle the threads are).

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
import contextlib
import http.client
import ipaddress
import itertools
import logging
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Sequence
from types import TracebackType
from urllib.parse import urlparse

import can_remote
from can_remote.server import RemoteServer

from common.cli import OneLineArgumentParser
from dbc.bus.config import BusConfigError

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


class _QuietServer(RemoteServer):
    """can_remote's server, but a connection that dies mid-frame is logged, not printed as a traceback.

    SO_REUSEADDR (``allow_reuse_address``, inherited from ``HTTPServer`` and stated here so it stays): a
    hub restarted on the same port right after the old one stopped must bind although the old one's
    connections are still in TIME_WAIT, so its clients can reconnect to the URL they know. It does not
    let two live hubs share a port (that would be SO_REUSEPORT, left off).
    """

    allow_reuse_address = True
    allow_reuse_port = False

    def handle_error(self, request: object, client_address: object) -> None:
        _log.debug("hub connection from %s ended with an error", client_address, exc_info=True)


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
            self._server = _QuietServer(host, port, interface="virtual", channel=self.channel)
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
        return len(self._server.clients)

    def close(self) -> None:
        """Stop accepting, close every client connection, release the port. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._server.shutdown()
        self._server.server_close()
        for protocol in list(self._server.clients):
            protocol.running = False
            ws = protocol._ws
            with contextlib.suppress(Exception):
                ws.close(1001, "hub closed")
            with contextlib.suppress(OSError):
                ws.socket.shutdown(socket.SHUT_RDWR)  # wakes the handler thread blocked in select()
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
