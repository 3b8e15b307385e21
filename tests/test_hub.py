"""The hub: every client hears every other client exactly once, in order, and never itself."""

from __future__ import annotations

import ipaddress
import re
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import can
import pytest

from dbc.bus.config import close_bus
from rig.bench.hub import READY_PREFIX, Hub, HubError, is_loopback, wait_for_hub


def client(url: str) -> can.BusABC:
    return can.Bus(interface="remote", channel=url, ignore_config=True)


def frame(can_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)


def drain(bus: can.BusABC, quiet_s: float = 0.2) -> list[can.Message]:
    out = []
    while (m := bus.recv(quiet_s)) is not None:
        out.append(m)
    return out


@pytest.fixture
def hub() -> Iterator[Hub]:
    with Hub() as h:
        yield h


def test_hub_listens_on_loopback_free_port(hub: Hub) -> None:
    assert hub.port > 0 and hub.url == f"ws://127.0.0.1:{hub.port}/"
    wait_for_hub(hub.url, 2.0)
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    unspecified = str(ipaddress.IPv4Address(0))  # the all-interfaces address
    assert not is_loopback(unspecified) and not is_loopback("192.168.1.10")


def test_frame_reaches_every_other_client_once_and_not_its_sender(hub: Hub, capfd: pytest.CaptureFixture[str]
                                                                  ) -> None:
    a, b, c = client(hub.url), client(hub.url), client(hub.url)
    try:
        a.send(frame(0x123, b"\xde\xad\xbe\xef"))
        for rx in (b, c):
            got = drain(rx)
            assert [(m.arbitration_id, bytes(m.data)) for m in got] == [(0x123, b"\xde\xad\xbe\xef")]
            assert abs(got[0].timestamp - time.time()) < 5.0  # the hub's wall clock
        assert drain(a) == []
    finally:
        for bus in (a, b, c):
            close_bus(bus)
    assert capfd.readouterr().err == ""  # can_remote's logging stays quiet


def test_thousand_frames_arrive_in_order_none_lost(hub: Hub) -> None:
    a, b = client(hub.url), client(hub.url)
    try:
        for i in range(1000):
            a.send(frame(0x100 + i % 0x600, i.to_bytes(4, "big")))
        got = []
        deadline = time.monotonic() + 10.0
        while len(got) < 1000 and time.monotonic() < deadline:
            m = b.recv(1.0)
            if m is not None:
                got.append(m)
        assert [int.from_bytes(m.data, "big") for m in got] == list(range(1000))
        assert [m.arbitration_id for m in got] == [0x100 + i % 0x600 for i in range(1000)]
        assert drain(b, 0.1) == []
    finally:
        close_bus(a)
        close_bus(b)


def test_two_hubs_do_not_share_frames(hub: Hub) -> None:
    with Hub() as other:
        assert other.port != hub.port and other.channel != hub.channel
        a1, b1, a2 = client(hub.url), client(hub.url), client(other.url)
        try:
            a1.send(frame(0x1, b"\x01"))
            a2.send(frame(0x2, b"\x02"))
            assert [m.arbitration_id for m in drain(b1)] == [0x1]  # not 0x2 from the other hub
            assert drain(a2) == []  # alone on its hub, and its own frame is not echoed
            assert drain(a1) == []
        finally:
            for bus in (a1, b1, a2):
                close_bus(bus)


def test_round_trip_latency_between_two_clients(hub: Hub) -> None:
    a, b = client(hub.url), client(hub.url)
    stop = threading.Event()

    def echo() -> None:
        while not stop.is_set():
            m = b.recv(0.1)
            if m is not None:
                b.send(frame(0x200, bytes(m.data)))

    t = threading.Thread(target=echo, daemon=True)
    t.start()
    try:
        rtts = []
        for i in range(200):
            t0 = time.perf_counter()
            a.send(frame(0x100, i.to_bytes(2, "big")))
            m = a.recv(2.0)
            assert m is not None and m.arbitration_id == 0x200 and int.from_bytes(m.data, "big") == i
            rtts.append(time.perf_counter() - t0)
            time.sleep(0.002)  # like a control cycle: the hub threads idle between frames
        p50 = statistics.median(rtts)
        print(f"hub round trip A->B->A: p50 {p50 * 1e3:.2f} ms, max {max(rtts) * 1e3:.2f} ms")
        assert p50 < 0.05  # loopback: well under a 10 ms control cycle (measured about 0.6 ms)
    finally:
        stop.set()
        t.join(2.0)
        close_bus(a)
        close_bus(b)


def test_closing_the_hub_disconnects_its_clients(hub: Hub) -> None:
    a = client(hub.url)
    hub.close()
    with pytest.raises(Exception):  # noqa: B017 - can_remote raises WebsocketClosed or OSError
        for _ in range(20):
            a.recv(0.1)
    close_bus(a)
    with pytest.raises(HubError):
        wait_for_hub(hub.url, 0.2)


def test_busy_port_is_a_one_line_error(hub: Hub) -> None:
    with pytest.raises(HubError) as info:
        Hub(port=hub.port)
    assert "\n" not in str(info.value) and str(hub.port) in str(info.value)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_serve_process_prints_ready_line_and_exits_cleanly(sig: signal.Signals) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "rig.bench.hub", "--port", "0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()
        match = re.fullmatch(re.escape(READY_PREFIX) + r"(ws://127\.0\.0\.1:(\d+)/)", line)
        assert match, line
        url = match.group(1)
        wait_for_hub(url, 2.0)
        a, b = client(url), client(url)
        a.send(frame(0x7, b"\x07"))
        assert [m.arbitration_id for m in drain(b)] == [0x7]
        close_bus(a)
        t0 = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=5)
        assert proc.returncode == 0, err
        assert time.monotonic() - t0 < 2.0
        assert err == "" and out == ""
        close_bus(b)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
