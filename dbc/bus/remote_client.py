"""The nodes' client for the rig's hub: python-can-remote's ``RemoteBus`` with a faster wire path.

The handshake (HTTP upgrade, ``bus_request``/``bus_response``) is can_remote's own; after it, frames
are sent as one pre-masked ``sendall`` and received through :class:`dbc.bus.ws_frames.FrameReader`
(one ``recv`` for whatever has arrived, no ``select`` while a whole frame is buffered). The bytes on
the wire are the same, so this client works with can_remote's server and the rig's relay alike.
``recv`` goes through python-can's ``BusABC.recv``, so ``can_filters`` apply (can_remote's own
``recv`` skipped them). A closed connection raises can_remote's ``WebsocketClosed``, as before, which
:class:`dbc.bus.reconnecting.ReconnectingBus` reports and recovers from.
"""

from __future__ import annotations

import contextlib
import json
import select
import socket
import struct
import time
from collections.abc import Sequence

import can
from can_remote.client import RemoteBus
from can_remote.protocol import RemoteError
from can_remote.websocket import WebsocketClosed

from .ws_frames import (
    BINARY,
    CLOSE,
    PING,
    PONG,
    TEXT,
    FrameReader,
    WireClosed,
    can_payload,
    frame_bytes,
    is_can_payload,
    message_from_payload,
)

__all__ = ["RemoteBusClient"]

_CLOSE_WAIT_S = 1.0


class RemoteBusClient(RemoteBus):
    """``RemoteBus`` whose per-frame send and receive avoid can_remote's per-byte loops."""

    def __init__(self, channel: str, **config: object) -> None:
        super().__init__(channel, **config)
        self._ws = self.remote_protocol._ws
        self._binary = bool(self.remote_protocol._use_binary)
        self._reader = FrameReader(self.socket)
        if config.get("can_filters"):  # can_remote only forwarded them to its server's virtual bus
            self.set_filters(config["can_filters"])  # type: ignore[arg-type]

    recv = can.BusABC.recv  # can_remote overrides recv and drops python-can's filtering

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if not self._binary:  # a server that speaks only the JSON protocol
            self.remote_protocol.send_msg(msg)
            return
        self._write(frame_bytes(BINARY, can_payload(msg), masked=True))

    def send_many(self, msgs: Sequence[can.Message]) -> None:
        """Several frames in one write (in order): a plant's step costs one system call, not nine."""
        if not self._binary:
            for msg in msgs:
                self.remote_protocol.send_msg(msg)
            return
        self._write(b"".join(frame_bytes(BINARY, can_payload(m), masked=True) for m in msgs))

    def _write(self, data: bytes) -> None:
        with self._ws._send_lock:
            if self._ws.closed:
                raise WebsocketClosed(1006, "connection already closed")
            self.socket.sendall(data)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                frame = self._reader.next()
                if frame is None:
                    remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
                    if not select.select([self.socket], [], [], remaining)[0]:
                        return None, False
                    self._reader.fill()
                    continue
            except WireClosed as exc:
                raise WebsocketClosed(1006, str(exc)) from None
            msg = self._event(*frame)
            if msg is not None:
                return msg, False
            if deadline is not None and time.monotonic() >= deadline and not self._reader.pending():
                return None, False

    def _event(self, opcode: int, payload: bytes) -> can.Message | None:
        if opcode == BINARY and is_can_payload(payload):
            return message_from_payload(payload)
        if opcode == TEXT:
            event = json.loads(payload.decode("utf-8"))
            if isinstance(event, dict) and event.get("type") == "error":
                raise RemoteError(event.get("payload"))
            if isinstance(event, dict) and event.get("type") == "message":
                return can.Message(**event["payload"])
            return None
        if opcode == PING:
            self._write(frame_bytes(PONG, payload, masked=True))
            return None
        if opcode == CLOSE:
            status = struct.unpack_from(">H", payload)[0] if len(payload) >= 2 else 1000
            self._ws.closed = True
            raise WebsocketClosed(status, payload[2:].decode("utf-8", "replace"))
        return None

    def shutdown(self) -> None:
        """Send CLOSE, wait up to 1 s for the peer's, close the socket; never hangs on a half-dead peer."""
        if self._is_shutdown:
            return
        with contextlib.suppress(OSError):
            self.socket.settimeout(_CLOSE_WAIT_S)  # a hub that stopped reading cannot hold the CLOSE write
        with contextlib.suppress(OSError, WebsocketClosed):
            self._write(frame_bytes(CLOSE, struct.pack(">H", 1000), masked=True))
        self._ws.closed = True
        deadline = time.monotonic() + _CLOSE_WAIT_S
        with contextlib.suppress(OSError, WireClosed, ValueError, BufferError):
            while time.monotonic() < deadline:
                frame = self._reader.next()
                if frame is None:
                    if not select.select([self.socket], [], [], max(0.0, deadline - time.monotonic()))[0]:
                        break
                    self._reader.fill()
                elif frame[0] == CLOSE:
                    break
        with contextlib.suppress(OSError):
            self.socket.shutdown(socket.SHUT_RDWR)
        with contextlib.suppress(OSError):
            self.socket.close()
        can.BusABC.shutdown(self)
