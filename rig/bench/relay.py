"""The hub's relay: each client's frames written straight to every other client, no thread hand-off.

python-can-remote's server gives each client its own ``virtual`` bus: a frame goes reader thread ->
deep copy into each other client's queue -> that client's sender thread -> socket, so every frame
crosses a thread hand-off (and the GIL) once per receiver, and the websocket bytes are parsed and
rebuilt byte by byte. Measured with ``benchmarks/hub_transport.py`` that is most of a lock-step step.
Here a client's reader thread parses its frames in bulk (:class:`dbc.bus.ws_frames.FrameReader`),
stamps each with the hub's wall clock once and writes the same bytes to every other client under
that client's write lock. What clients see is unchanged (tests/test_hub.py): every other client gets
each frame once, the sender does not (unless it asked with ``receive_own_messages``), frames of one
sender stay in order, JSON-protocol clients get JSON.

A receiver that reads slower than the bus (a logger on a busy machine) holds its senders back once the
socket buffers between them (megabytes on loopback) are full: the bus stays lossless, as a lock-step
run must. One that stops reading altogether would stall the bench: a write that cannot complete within
:data:`WRITE_TIMEOUT_S` drops that client (counted in :attr:`RelayServer.dropped_clients`).
"""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
from typing import Any

import can
from can_remote.server import ClientRequestHandler, RemoteServer
from can_remote.websocket import get_accept_key

from dbc.bus.ws_frames import (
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
    restamp,
)

__all__ = ["WRITE_TIMEOUT_S", "RelayServer"]

WRITE_TIMEOUT_S = 10.0
_IDLE_POLL_S = 0.5


class _Client:
    """One connected websocket: its socket, protocol choice and write lock."""

    def __init__(self, server: RelayServer, sock: socket.socket, binary: bool) -> None:
        self.server = server
        self.sock = sock
        self.binary = binary
        self.receive_own = False
        self.channel_info = f"rig hub relay on {server.channel}"
        self.lock = threading.Lock()
        self.alive = True
        self.reader = FrameReader(sock)
        self._periodic: dict[int, Any] = {}

    def write(self, data: bytes) -> None:
        if not self.alive:
            return
        try:
            with self.lock:
                if self.alive:
                    self.sock.sendall(data)
        except TimeoutError:  # a client that does not read: dropped, and counted
            self.server.drop(self, stuck=True)
        except OSError:  # it went away (reset, broken pipe): its own reader thread ends too
            self.server.drop(self)

    def write_event(self, event_type: str, payload: object) -> None:
        self.write(frame_bytes(TEXT, json.dumps({"type": event_type, "payload": payload}).encode(), masked=False))

    def _next(self) -> tuple[int, bytes]:
        while True:
            frame = self.reader.next()
            if frame is not None:
                return frame
            try:
                self.reader.fill()
            except TimeoutError:  # idle: look whether the hub is closing
                if not self.alive or self.server.closing:
                    raise WireClosed("hub closing") from None

    def handshake(self) -> None:
        opcode, payload = self._next()
        event = json.loads(payload.decode("utf-8")) if opcode == TEXT else None
        if not isinstance(event, dict) or event.get("type") != "bus_request":
            self.write_event("error", "the first message must be a bus_request")
            raise WireClosed("no bus_request")
        payload = event.get("payload")
        config = payload.get("config") if isinstance(payload, dict) else None
        self.receive_own = bool(config.get("receive_own_messages", False)) if isinstance(config, dict) else False
        self.sock.settimeout(WRITE_TIMEOUT_S)  # from now on other threads write to it
        answer = {"type": "bus_response", "payload": {"channel_info": self.channel_info}}
        response = frame_bytes(TEXT, json.dumps(answer).encode(), masked=False)
        with self.lock:  # joined and answered at once: no relayed frame can come before the answer,
            self.server.add(self)  # and every frame after it is relayed to this client
            self.sock.sendall(response)

    def serve(self) -> None:
        """Relay this client's frames until it closes or the hub does.

        Every CAN frame that one ``recv`` brought is relayed in one write per receiver: a plant's
        9 frames of a step cost each receiver one system call, not nine.
        """
        while self.alive:
            opcode, payload = self._next()
            bodies: list[bytes] = []
            while True:
                if opcode == BINARY and is_can_payload(payload):
                    bodies.append(restamp(payload, time.time()))
                else:
                    if bodies:
                        self.server.relay(bodies, self)
                        bodies = []
                    if not self._control(opcode, payload):
                        return
                frame = self.reader.next()
                if frame is None:
                    break
                opcode, payload = frame
            if bodies:
                self.server.relay(bodies, self)

    def _control(self, opcode: int, payload: bytes) -> bool:
        """A non-CAN frame; False once the client closed."""
        if opcode == TEXT:
            self._text(json.loads(payload.decode("utf-8")))
        elif opcode == PING:
            self.write(frame_bytes(PONG, payload, masked=False))
        elif opcode == CLOSE:
            self.write(frame_bytes(CLOSE, payload[:2], masked=False))
            return False
        return True

    def _text(self, event: object) -> None:
        if not isinstance(event, dict):
            return
        kind, payload = event.get("type"), event.get("payload")
        if kind == "message" and isinstance(payload, dict):
            msg = can.Message(**payload)
            self.server.relay([can_payload(msg, time.time())], self)
        elif kind == "periodic_start" and isinstance(payload, dict) and float(payload.get("period", 0)) > 0:
            msg = can.Message(**payload["msg"])
            old = self._periodic.pop(msg.arbitration_id, None)
            if old is not None:
                old.stop()
            self._periodic[msg.arbitration_id] = can.broadcastmanager.ThreadBasedCyclicSendTask(
                _Sender(self), threading.Lock(), msg, payload["period"], payload.get("duration"))
        elif kind == "periodic_stop":
            task = self._periodic.pop(payload, None)  # type: ignore[arg-type]
            if task is not None:
                task.stop()

    def stop_periodic(self) -> None:
        for task in self._periodic.values():
            task.stop()
        self._periodic.clear()


class _Sender:
    """What python-can's cyclic task needs of a bus: ``send``, here relaying as this client."""

    def __init__(self, client: _Client) -> None:
        self.client = client

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.client.server.relay([can_payload(msg, time.time())], self.client)


class _RelayHandler(ClientRequestHandler):
    """can_remote's request handler (its trace web page stays), with the relay behind the websocket."""

    def start_websocket(self) -> None:
        self.send_response(101)
        self.send_header("Upgrade", "WebSocket")
        self.send_header("Connection", "Upgrade")
        self.send_header("Sec-WebSocket-Accept", get_accept_key(self.headers["Sec-WebSocket-Key"]))
        offered = [p.strip() for p in self.headers.get("Sec-WebSocket-Protocol", "can.json.v1").split(",")]
        binary = "can.binary+json.v1" in offered
        self.send_header("Sec-WebSocket-Protocol", "can.binary+json.v1" if binary else "can.json.v1")
        self.end_headers()
        self.wfile.flush()
        sock: socket.socket = self.request
        sock.settimeout(_IDLE_POLL_S)
        client = _Client(self.server, sock, binary)  # type: ignore[arg-type]
        try:
            client.handshake()
            client.serve()
        except (WireClosed, OSError, ValueError, KeyError, TypeError, AttributeError):
            pass  # a client that went away or spoke nonsense ends only its own connection
        finally:
            self.server.drop(client)  # type: ignore[attr-defined]
            client.stop_periodic()
        self.close_connection = True


class RelayServer(RemoteServer):
    """can_remote's HTTP server with the relay as its websocket behaviour."""

    daemon_threads = True
    allow_reuse_address = True
    allow_reuse_port = False

    def __init__(self, host: str, port: int, channel: str) -> None:
        self.channel = channel
        self.closing = False
        self.dropped_clients = 0
        self._clients_lock = threading.Lock()
        self.relay_clients: tuple[_Client, ...] = ()
        super().__init__(host, port, interface="virtual", channel=channel)
        self.RequestHandlerClass = _RelayHandler

    def add(self, client: _Client) -> None:
        """Join ``client``; :class:`WireClosed` once the hub is closing (it would never be shut)."""
        with self._clients_lock:
            if self.closing:
                raise WireClosed("hub closing")
            self.relay_clients = (*self.relay_clients, client)

    def drop(self, client: _Client, *, stuck: bool = False) -> None:
        """Forget ``client`` and shut its socket (its reader thread then ends); ``stuck``: a write failed."""
        with self._clients_lock:
            if client not in self.relay_clients:
                return
            self.relay_clients = tuple(c for c in self.relay_clients if c is not client)
            if stuck and not self.closing:
                self.dropped_clients += 1
        client.alive = False
        with contextlib.suppress(OSError):
            client.sock.shutdown(socket.SHUT_RDWR)

    def relay(self, bodies: list[bytes], sender: _Client) -> None:
        """Binary CAN messages to every client but the sender (unless it asked for its own), in order."""
        binary = b"".join(frame_bytes(BINARY, b, masked=False) for b in bodies)
        text = None
        for c in self.relay_clients:  # a snapshot: the tuple is replaced, never changed
            if c is sender and not c.receive_own:
                continue
            if c.binary:
                c.write(binary)
            else:
                if text is None:
                    text = b"".join(_json_frame(message_from_payload(b)) for b in bodies)
                c.write(text)

    def handle_error(self, request: object, client_address: object) -> None:
        pass  # a connection that died mid-request ends itself; nothing for stderr

    def close_clients(self) -> None:
        """No client joins any more; each gets a CLOSE frame (the last thing written to it) and is shut."""
        with self._clients_lock:
            self.closing = True
        close = frame_bytes(CLOSE, (1001).to_bytes(2, "big") + b"hub closed", masked=False)
        for c in self.relay_clients:
            with contextlib.suppress(OSError), c.lock:
                c.alive = False
                c.sock.sendall(close)
            self.drop(c)


def _json_frame(msg: can.Message) -> bytes:
    payload = {"timestamp": msg.timestamp, "arbitration_id": msg.arbitration_id, "is_extended_id": msg.is_extended_id,
               "is_remote_frame": msg.is_remote_frame, "is_error_frame": msg.is_error_frame, "dlc": msg.dlc,
               "data": list(msg.data)}
    if msg.is_fd:
        payload.update(is_fd=True, bitrate_switch=msg.bitrate_switch, error_state_indicator=msg.error_state_indicator)
    return frame_bytes(TEXT, json.dumps({"type": "message", "payload": payload}).encode(), masked=False)


