"""A python-can bus that survives its connection going away and reconnects when it is back.

Why: between processes the default bus is the rig's hub (a TCP server). When the hub stops, can_remote's
client raises ``OSError`` or ``can_remote.websocket.WebsocketClosed`` (not a ``can.CanError``) from
``recv``/``send``, and a node that lets that through exits with a traceback. A HIL bench must instead
behave like a node on a real CAN bus whose cable was pulled: say so once, keep its own timing, and carry
on when the bus is back. :class:`ReconnectingBus` does that for any inner bus a factory can open.

While the bus is down:

- ``recv(timeout)`` never raises: it waits out its timeout and returns None, and reopens the inner bus
  at most every ``retry_s`` (a node's receive loop therefore keeps its pace and its stop checks);
- ``send`` drops the frame and counts it (:attr:`frames_dropped_while_down`); if a retry is due it tries
  to reopen first, so a node that only sends comes back too;
- one line goes to stderr when the bus is lost and one when it is back, never one per frame.

:attr:`generation` counts reconnections: a lock-step node that sees it change knows the frames in flight
were lost and must resend. A real ``can.BusABC`` subclass (``_recv_internal`` and ``send``), so
``can.Notifier``, filters and ``send_periodic`` work on it. Limit: a reopen attempt blocks for as long as
the interface takes to open (a refused connection on loopback: well under a millisecond).
"""

from __future__ import annotations

import contextlib
import socket
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TextIO

import can

from dbc.bus.batch import send_all
from dbc.bus.closing import close_bus

__all__ = ["DEFAULT_RETRY_S", "ReconnectingBus"]

DEFAULT_RETRY_S = 0.5


def _one_line(exc: BaseException) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _discard(bus: can.BusABC) -> None:
    """Close a bus whose peer is gone, without hanging and without raising.

    The socket is shut down first: can_remote's ``shutdown()`` waits for the peer's close frame in a loop,
    and a peer that is half alive would never send it.
    """
    sock = getattr(bus, "socket", None)
    if isinstance(sock, socket.socket):
        with contextlib.suppress(OSError):
            sock.shutdown(socket.SHUT_RDWR)
    close_bus(bus)


class ReconnectingBus(can.BusABC):
    """Wraps the bus ``factory()`` opens; reopens it after any failure (see the module docstring).

    The first open happens here and is not retried: a wrong URL at start is the factory's own error.
    ``where`` names the bus in the two status lines (e.g. ``remote ws://127.0.0.1:54701/``).
    """

    def __init__(self, factory: Callable[[], can.BusABC], where: str, *, retry_s: float = DEFAULT_RETRY_S,
                 stream: TextIO | None = None, can_filters: can.typechecking.CanFilters | None = None) -> None:
        self._factory = factory
        self.where = where
        self.retry_s = float(retry_s)
        self._stream = stream
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._inner: can.BusABC | None = factory()  # before BusABC.__init__: a failure leaves nothing to shut down
        self.channel = getattr(self._inner, "channel", None)
        self.disconnects = 0
        self.frames_dropped_while_down = 0
        self.generation = 0
        self.last_error: str | None = None
        self._down_since = 0.0
        self._dropped_at_loss = 0
        self._next_try = 0.0
        super().__init__(channel=self.channel, can_filters=can_filters)

    # ---------------------------------------------------------------- state
    @property
    def connected(self) -> bool:
        """True while an inner bus is open."""
        return self._inner is not None

    @property
    def channel_info(self) -> str:  # type: ignore[override]
        inner = self._inner
        return str(inner.channel_info) if inner is not None else f"{self.where} (reconnecting)"

    @property
    def state(self) -> can.BusState:
        """The inner bus's state; ``ERROR`` while disconnected."""
        inner = self._inner
        return inner.state if inner is not None else can.BusState.ERROR

    @state.setter
    def state(self, new_state: can.BusState) -> None:
        if self._inner is not None:
            self._inner.state = new_state

    # ---------------------------------------------------------------- reporting
    def _report(self, line: str) -> None:
        with contextlib.suppress(Exception):  # a closed stderr must not take the node down
            print(line, file=self._stream if self._stream is not None else sys.stderr, flush=True)

    def _lose(self, inner: can.BusABC, exc: BaseException) -> None:
        """``inner`` failed: mark the bus down (once, whichever thread sees it first) and close it."""
        with self._lock:
            if self._inner is not inner:
                return  # already handled, or shut down meanwhile
            self._inner = None
            now = time.monotonic()
            self.disconnects += 1
            self.last_error = _one_line(exc)
            self._down_since = now
            self._dropped_at_loss = self.frames_dropped_while_down
            self._next_try = now + self.retry_s
        if not self._closing.is_set():
            self._report(f"bus lost: {self.last_error}; reconnecting to {self.where} every {self.retry_s:g} s")
        _discard(inner)

    def _reopen_if_due(self) -> bool:
        """Try to reopen if the retry interval has passed; True if the bus is up afterwards."""
        if self._closing.is_set() or time.monotonic() < self._next_try:
            return self._inner is not None
        with self._lock:
            if self._inner is not None or self._closing.is_set():
                return self._inner is not None
            try:
                inner = self._factory()
            except Exception as exc:  # still down: try again later, quietly
                self.last_error = _one_line(exc)
                self._next_try = time.monotonic() + self.retry_s
                return False
            self._inner = inner
            self.generation += 1
            elapsed = time.monotonic() - self._down_since
            not_sent = self.frames_dropped_while_down - self._dropped_at_loss
        self._report(f"bus back after {elapsed:.1f} s ({not_sent} frames not sent)")
        return True

    def _check_open(self) -> None:
        if self._closing.is_set():
            raise can.CanOperationError(f"bus {self.where} is shut down")

    # ---------------------------------------------------------------- BusABC
    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        """One attempt; BusABC.recv calls again with the time left, so a reopen mid-timeout still delivers."""
        self._check_open()
        inner = self._inner
        if inner is not None:
            try:
                return inner.recv(timeout), False
            except Exception as exc:  # OSError, WebsocketClosed, can.CanError, ValueError on a closed fd, ...
                self._lose(inner, exc)
                return None, False
        if self._reopen_if_due():
            return None, False
        wait = self._next_try - time.monotonic()
        if timeout is not None:
            wait = min(wait, timeout)
        self._closing.wait(max(0.0, wait))
        return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send on the inner bus; while down (or if this send fails) the frame is dropped and counted."""
        self._deliver(lambda inner: inner.send(msg, timeout), 1)

    def send_many(self, msgs: Sequence[can.Message]) -> None:
        """:meth:`send` for several frames, in one write where the inner bus can (``dbc.bus.batch``)."""
        self._deliver(lambda inner: send_all(inner, msgs), len(msgs))

    def _deliver(self, write: Callable[[can.BusABC], None], n_frames: int) -> None:
        self._check_open()
        inner = self._inner
        if inner is None and self._reopen_if_due():
            inner = self._inner
        if inner is not None:
            try:
                write(inner)
                return
            except Exception as exc:
                self._lose(inner, exc)
        with self._lock:
            self.frames_dropped_while_down += n_frames

    def flush_tx_buffer(self) -> None:
        inner = self._inner
        if inner is not None:
            with contextlib.suppress(Exception):
                inner.flush_tx_buffer()

    def shutdown(self) -> None:
        """Close the inner bus if open; never raises (the peer may be gone already). Idempotent."""
        if self._is_shutdown:
            return
        self._closing.set()
        with self._lock:
            inner, self._inner = self._inner, None
        if inner is not None:
            close_bus(inner)
        with contextlib.suppress(Exception):
            super().shutdown()
