"""The relay behind the hub and the nodes' faster client, against python-can-remote's own peers.

tests/test_hub.py drives the hub with can_remote's own client; here the other directions: the
nodes' client (dbc.bus.remote_client) on can_remote's own server, a JSON-protocol client, a
client that asks for its own frames, python-can's periodic sends through the hub, a receiver
whose connection dies mid-run, and every CAN flag through the binary wire format.
"""

from __future__ import annotations

import socket
import struct
import threading
import time
from collections.abc import Iterator

import can
import pytest
from can_remote.client import RemoteClientProtocol
from can_remote.server import RemoteServer
from can_remote.websocket import WebSocket

from dbc.bus.config import BusConfig, close_bus, open_bus
from dbc.bus.remote_client import RemoteBusClient
from dbc.bus.ws_frames import BINARY, FrameReader, can_payload, frame_bytes, message_from_payload
from rig.bench.hub import Hub
from tests.test_hub import drain, frame


def _frame(can_id: int, data: bytes) -> can.Message:
    return frame(can_id, data)


def _drain(bus: can.BusABC) -> list[can.Message]:
    return drain(bus, 0.3)


@pytest.fixture
def hub() -> Iterator[Hub]:
    with Hub() as h:
        yield h


def test_open_bus_gives_the_fast_client_and_it_talks_to_can_remotes_own_server() -> None:
    server = RemoteServer("127.0.0.1", 0, interface="virtual", channel="relay-test-plain")
    t = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    t.start()
    url = f"ws://127.0.0.1:{server.server_port}/"
    a = open_bus(BusConfig("remote", url))
    b = can.Bus(interface="remote", channel=url, ignore_config=True)  # can_remote's own client
    try:
        assert isinstance(a, RemoteBusClient)
        for i in range(50):
            a.send(_frame(0x120, i.to_bytes(2, "big")))
        got = _drain(b)
        assert [int.from_bytes(m.data, "big") for m in got] == list(range(50))
        b.send(_frame(0x121, b"\x01\x02"))
        m = a.recv(2.0)
        assert m is not None and m.arbitration_id == 0x121 and bytes(m.data) == b"\x01\x02"
    finally:
        close_bus(a)
        close_bus(b)
        server.shutdown()
        server.server_close()


@pytest.mark.parametrize("kw", [dict(is_extended_id=True), dict(is_remote_frame=True, dlc=4, data=b""),
                                dict(is_error_frame=True), dict(is_fd=True, bitrate_switch=True,
                                                                error_state_indicator=True, data=bytes(range(12)))])
def test_every_flag_survives_the_binary_wire_format(kw: dict) -> None:
    data = kw.pop("data", b"\x01\x02\x03")
    msg = can.Message(arbitration_id=0x1ABCDE if kw.get("is_extended_id") else 0x123, data=data, timestamp=12.5,
                      check=False, **kw)
    back = message_from_payload(can_payload(msg))
    assert back.equals(msg, timestamp_delta=0.0), (back, msg)


def test_frame_reader_splits_a_stream_cut_anywhere() -> None:
    msgs = [_frame(0x100 + i, bytes([i] * (i % 9))) for i in range(40)]
    stream = b"".join(frame_bytes(BINARY, can_payload(m), masked=i % 2 == 0) for i, m in enumerate(msgs))
    left, right = socket.socketpair()
    try:
        reader = FrameReader(right)
        got = []
        for cut in range(0, len(stream), 7):  # arrives in 7-byte pieces
            left.sendall(stream[cut:cut + 7])
            reader.fill()
            while (f := reader.next()) is not None:
                got.append(message_from_payload(f[1]))
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(m.arbitration_id, bytes(m.data)) for m in msgs]
    finally:
        left.close()
        right.close()


def test_a_json_protocol_client_receives_and_sends_through_the_relay(hub: Hub) -> None:
    ws = WebSocket(hub.url, ["can.json.v1"])
    proto = RemoteClientProtocol({}, ws)
    a = open_bus(BusConfig("remote", hub.url))
    try:
        a.send(_frame(0x200, b"\xaa\xbb"))
        event = proto.recv(2.0)
        assert isinstance(event, can.Message) and event.arbitration_id == 0x200 and bytes(event.data) == b"\xaa\xbb"
        proto.send_msg(_frame(0x201, b"\x05"))
        m = a.recv(2.0)
        assert m is not None and m.arbitration_id == 0x201 and bytes(m.data) == b"\x05"
    finally:
        close_bus(a)
        ws.close()


def test_receive_own_messages_is_honoured(hub: Hub) -> None:
    own = open_bus(BusConfig("remote", hub.url), receive_own_messages=True)
    plain = open_bus(BusConfig("remote", hub.url))
    try:
        own.send(_frame(0x300, b"\x01"))
        plain.send(_frame(0x301, b"\x02"))
        assert sorted(m.arbitration_id for m in _drain(own)) == [0x300, 0x301]
        assert [m.arbitration_id for m in _drain(plain)] == [0x300]
    finally:
        close_bus(own)
        close_bus(plain)


def test_periodic_send_runs_in_the_hub(hub: Hub) -> None:
    a = can.Bus(interface="remote", channel=hub.url, ignore_config=True)  # can_remote's client asks the hub
    b = open_bus(BusConfig("remote", hub.url))
    try:
        task = a.send_periodic(_frame(0x400, b"\x04"), 0.02)
        time.sleep(0.5)
        task.stop()
        time.sleep(0.1)
        n = sum(m.arbitration_id == 0x400 for m in _drain(b))
        assert 15 <= n <= 30, n  # 25 expected in 0.5 s at 20 ms
    finally:
        close_bus(a)
        close_bus(b)


def test_a_receiver_that_dies_is_dropped_and_the_others_lose_nothing(hub: Hub) -> None:
    a, b = open_bus(BusConfig("remote", hub.url)), open_bus(BusConfig("remote", hub.url))
    dead = open_bus(BusConfig("remote", hub.url))
    try:
        assert hub.client_count == 3
        dead.socket.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        dead.socket.close()  # a reset, as a killed process leaves behind
        for i in range(500):
            a.send(_frame(0x500, i.to_bytes(2, "big")))
        got = _drain(b)
        assert [int.from_bytes(m.data, "big") for m in got] == list(range(500))
        deadline = time.monotonic() + 2.0
        while hub.client_count != 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert hub.client_count == 2
        assert hub._server.dropped_clients == 0  # a reset is a client that left, not one that stopped reading
    finally:
        close_bus(a)
        close_bus(b)
        close_bus(dead)


def test_can_filters_apply_on_the_fast_client(hub: Hub) -> None:
    a = open_bus(BusConfig("remote", hub.url))
    b = RemoteBusClient(hub.url)
    b.set_filters([{"can_id": 0x600, "can_mask": 0x7FF}])
    try:
        for can_id in (0x600, 0x601, 0x600):
            a.send(_frame(can_id, b"\x00"))
        assert [m.arbitration_id for m in _drain(b)] == [0x600, 0x600]
    finally:
        close_bus(a)
        close_bus(b)


def test_send_many_arrives_in_order_as_one_burst_and_is_counted_while_the_hub_is_down() -> None:
    from dbc.bus.batch import send_all

    hub = Hub()
    a = open_bus(BusConfig("remote", hub.url), reconnect=True)
    b = open_bus(BusConfig("remote", hub.url))
    try:
        send_all(a, [_frame(0x700 + i, bytes([i])) for i in range(9)])
        assert [m.arbitration_id for m in _drain(b)] == [0x700 + i for i in range(9)]
        hub.close()
        for _ in range(20):  # the reconnecting bus notices the loss on a receive or a send
            a.recv(0.05)
        send_all(a, [_frame(0x710, b"\x00")] * 5)
        assert a.frames_dropped_while_down >= 5
    finally:
        close_bus(a)
        close_bus(b)
        hub.close()


def test_send_all_falls_back_to_single_sends_on_other_buses() -> None:
    from dbc.bus.batch import send_all

    with can.Bus(interface="virtual", channel="batch") as a, can.Bus(interface="virtual", channel="batch") as b:
        send_all(a, [_frame(0x10 + i, b"") for i in range(3)])
        assert [b.recv(1.0).arbitration_id for _ in range(3)] == [0x10, 0x11, 0x12]


def test_frame_reader_parses_a_large_backlog_in_few_reads() -> None:
    msgs = [_frame(0x100 + i % 0x600, i.to_bytes(4, "big")) for i in range(3000)]
    stream = b"".join(frame_bytes(BINARY, can_payload(m), masked=True) for m in msgs)
    left, right = socket.socketpair()
    try:
        threading.Thread(target=left.sendall, args=(stream,), daemon=True).start()
        reader, got, reads = FrameReader(right), [], 0
        while len(got) < len(msgs):
            reader.fill()
            reads += 1
            while (f := reader.next()) is not None:
                got.append(int.from_bytes(message_from_payload(f[1]).data, "big"))
        assert got == list(range(3000)) and reads < 100  # about 100 KB in chunks of up to 64 KB
    finally:
        left.close()
        right.close()


def test_clients_join_cleanly_while_frames_are_flowing(hub: Hub) -> None:
    """The answer to a join is written before any relayed frame (can_remote's client expects it first)."""
    sender = open_bus(BusConfig("remote", hub.url))
    stop = threading.Event()

    def spam() -> None:
        while not stop.is_set():
            sender.send_many([_frame(0x123, b"\x01")] * 9)

    t = threading.Thread(target=spam, daemon=True)
    t.start()
    try:
        for _ in range(15):
            joined = can.Bus(interface="remote", channel=hub.url, ignore_config=True)  # can_remote's own client
            assert joined.recv(2.0) is not None
            close_bus(joined)
    finally:
        stop.set()
        t.join(2.0)
        close_bus(sender)


def test_filters_given_at_open_apply_and_a_closing_hub_takes_no_one(hub: Hub) -> None:
    a = open_bus(BusConfig("remote", hub.url))
    b = RemoteBusClient(hub.url, can_filters=[{"can_id": 0x610, "can_mask": 0x7FF}])
    try:
        for can_id in (0x610, 0x611):
            a.send(_frame(can_id, b"\x00"))
        assert [m.arbitration_id for m in _drain(b)] == [0x610]
    finally:
        close_bus(a)
        close_bus(b)
    hub._server.close_clients()
    with pytest.raises(Exception):  # noqa: B017 - the join is refused: can_remote raises on the missing answer
        can.Bus(interface="remote", channel=hub.url, ignore_config=True)


def test_a_frame_announcing_gigabytes_is_refused() -> None:
    from dbc.bus.ws_frames import WireClosed

    left, right = socket.socketpair()
    try:
        left.sendall(bytes([0x82, 127]) + (1 << 40).to_bytes(8, "big"))
        reader = FrameReader(right)
        reader.fill()
        with pytest.raises(WireClosed):
            reader.next()
    finally:
        left.close()
        right.close()
