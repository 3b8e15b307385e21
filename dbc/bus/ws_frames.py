"""python-can-remote's wire format, read and written without per-byte Python loops.

python-can-remote (0.3.0) speaks RFC 6455 websockets with one CAN frame per binary message
(``can.binary+json.v1``: type byte 1, then ``>dIBB`` timestamp, ID, DLC, flags, then the data bytes)
and JSON text messages for everything else. Its own reader makes three ``recv`` calls and one
``select`` per frame and (un)masks payloads byte by byte; at 12 frames and three or four receivers
per control step that is most of a lock-step step's time. Here the same bytes are produced and
parsed with one buffered ``recv`` for many frames and whole-integer XOR masking. The hub
(:mod:`rig.bench.relay`) and the nodes' client (:mod:`dbc.bus.remote_client`) share it; any
python-can-remote peer still understands both (tests/test_hub.py runs can_remote's own client).
"""

from __future__ import annotations

import os
import socket
import struct

import can

__all__ = ["BINARY", "CLOSE", "PING", "PONG", "TEXT", "FrameReader", "WireClosed", "can_payload", "frame_bytes",
           "is_can_payload", "message_from_payload", "restamp"]

TEXT, BINARY, CLOSE, PING, PONG = 0x1, 0x2, 0x8, 0x9, 0xA
_CAN_HEADER = struct.Struct(">dIBB")  # timestamp, arbitration ID, DLC, flags (can_remote.protocol)
_CAN_TYPE = 1
_EXT, _RTR, _ERR, _FD, _BRS, _ESI = 0x1, 0x2, 0x4, 0x8, 0x10, 0x20
_READ_CHUNK = 65536
MAX_FRAME_BYTES = 1 << 20
"""A longer websocket frame is refused (a CAN message is 15-79 bytes; JSON events a few hundred):
a peer announcing gigabytes would otherwise grow the buffer without end."""


class WireClosed(ConnectionError):
    """The peer closed the websocket (a CLOSE frame) or the TCP connection."""


def _xor(data: bytes | bytearray | memoryview, mask: bytes) -> bytes:
    n = len(data)
    if n == 0:
        return b""
    key = (mask * (n // 4 + 1))[:n]
    return (int.from_bytes(data, "little") ^ int.from_bytes(key, "little")).to_bytes(n, "little")


def frame_bytes(opcode: int, payload: bytes | bytearray, *, masked: bool) -> bytes:
    """One complete websocket frame (FIN set); clients must mask (RFC 6455 5.3), servers must not."""
    n = len(payload)
    head = bytearray((0x80 | opcode,))
    bit = 0x80 if masked else 0
    if n <= 125:
        head.append(bit | n)
    elif n <= 0xFFFF:
        head.append(bit | 126)
        head += struct.pack(">H", n)
    else:
        head.append(bit | 127)
        head += struct.pack(">Q", n)
    if not masked:
        return bytes(head) + bytes(payload)
    mask = os.urandom(4)
    return bytes(head) + mask + _xor(payload, mask)


def can_payload(msg: can.Message, timestamp: float | None = None) -> bytes:
    """The binary message body of one CAN frame, as can_remote's ``send_msg`` writes it."""
    flags = ((_EXT if msg.is_extended_id else 0) | (_RTR if msg.is_remote_frame else 0)
             | (_ERR if msg.is_error_frame else 0) | (_FD if msg.is_fd else 0)
             | (_BRS if msg.bitrate_switch else 0) | (_ESI if msg.error_state_indicator else 0))
    ts = msg.timestamp if timestamp is None else timestamp
    return bytes((_CAN_TYPE,)) + _CAN_HEADER.pack(ts, msg.arbitration_id, msg.dlc, flags) + bytes(msg.data)


def restamp(payload: bytes | bytearray, timestamp: float) -> bytes:
    """The same CAN body with its timestamp replaced (the hub stamps frames when it relays them)."""
    return bytes((_CAN_TYPE,)) + struct.pack(">d", timestamp) + bytes(payload[9:])


def is_can_payload(payload: bytes | bytearray) -> bool:
    return len(payload) >= 1 + _CAN_HEADER.size and payload[0] == _CAN_TYPE


def message_from_payload(payload: bytes | bytearray) -> can.Message:
    """The :class:`can.Message` of one binary CAN body (see :func:`can_payload`)."""
    ts, arb_id, dlc, flags = _CAN_HEADER.unpack_from(payload, 1)
    return can.Message(timestamp=ts, arbitration_id=arb_id, dlc=dlc, is_extended_id=bool(flags & _EXT),
                       is_remote_frame=bool(flags & _RTR), is_error_frame=bool(flags & _ERR),
                       is_fd=bool(flags & _FD), bitrate_switch=bool(flags & _BRS),
                       error_state_indicator=bool(flags & _ESI), data=payload[1 + _CAN_HEADER.size:],
                       check=False)


class FrameReader:
    """Whole websocket frames out of one socket, reading as much as is there at each ``recv``.

    Fragmented messages (FIN clear) are not used by python-can-remote and are refused.
    """

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self._buf = bytearray()
        self._pos = 0  # parsed up to here; the buffer is compacted on the next fill, not per frame

    def pending(self) -> bool:
        """Whether a whole frame is already buffered (no ``recv`` needed for the next one)."""
        return self._parse(peek=True) is not None

    def fill(self) -> None:
        """One ``recv`` (blocking as the socket is set); :class:`WireClosed` at end of stream."""
        chunk = self.sock.recv(_READ_CHUNK)
        if not chunk:
            raise WireClosed("connection closed")
        if self._pos:
            del self._buf[:self._pos]
            self._pos = 0
        self._buf += chunk

    def next(self) -> tuple[int, bytes] | None:
        """The next buffered frame ``(opcode, unmasked payload)``, or None until more bytes arrive."""
        return self._parse(peek=False)

    def _parse(self, *, peek: bool) -> tuple[int, bytes] | None:
        buf, start = self._buf, self._pos
        if len(buf) - start < 2:
            return None
        b1, b2 = buf[start], buf[start + 1]
        if not b1 & 0x80:
            raise WireClosed("fragmented websocket message (not used by python-can-remote)")
        n, pos = b2 & 0x7F, start + 2
        if n == 126:
            if len(buf) < pos + 2:
                return None
            n, pos = struct.unpack_from(">H", buf, pos)[0], pos + 2
        elif n == 127:
            if len(buf) < pos + 8:
                return None
            n, pos = struct.unpack_from(">Q", buf, pos)[0], pos + 8
        if n > MAX_FRAME_BYTES:
            raise WireClosed(f"websocket frame of {n} bytes (at most {MAX_FRAME_BYTES})")
        masked = b2 & 0x80
        end = pos + (4 if masked else 0) + n
        if len(buf) < end:
            return None
        if peek:
            return b1 & 0x0F, b""
        payload = _xor(bytes(buf[pos + 4:end]), bytes(buf[pos:pos + 4])) if masked else bytes(buf[pos:end])
        self._pos = end
        return b1 & 0x0F, payload
