"""A node's bus survives the hub going away and comes back when a hub listens on the same port again."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from dbc.bus.config import BusConfig, BusConfigError, ReconnectingBus, close_bus, open_bus
from rig.bench.hub import Hub
from rig.bench.logger import run_logger


def frame(can_id: int, data: bytes = b"\x01") -> can.Message:
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False)


def recv_id(bus: can.BusABC, timeout_s: float = 2.0) -> int | None:
    m = bus.recv(timeout_s)
    return None if m is None else m.arbitration_id


def wait_until(cond, bus: can.BusABC, timeout_s: float = 5.0) -> None:
    """Poll ``bus.recv`` (which is what drives a ReconnectingBus) until ``cond()``."""
    deadline = time.monotonic() + timeout_s
    while not cond():
        assert time.monotonic() < deadline, "condition not reached"
        bus.recv(0.05)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def hub() -> Iterator[Hub]:
    with Hub() as h:
        yield h


def test_lost_hub_is_reported_once_and_a_new_hub_on_the_port_brings_it_back(
        hub: Hub, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = BusConfig("remote", hub.url)
    rb = open_bus(cfg, reconnect=True)
    plain = open_bus(cfg)
    assert isinstance(rb, ReconnectingBus) and rb.connected and rb.generation == 0
    try:
        rb.send(frame(0x101))
        assert recv_id(plain) == 0x101
        plain.send(frame(0x202))
        assert recv_id(rb) == 0x202

        hub.close()
        close_bus(plain)
        t0 = time.monotonic()
        for _ in range(5):
            assert rb.recv(0.1) is None  # never raises, waits out its timeout
        assert time.monotonic() - t0 >= 0.35
        assert rb.disconnects == 1 and not rb.connected and rb.state == can.BusState.ERROR
        for i in range(3):
            rb.send(frame(0x300 + i))  # dropped and counted, no exception
        assert rb.frames_dropped_while_down == 3
        assert rb.recv(0) is None  # a zero timeout returns at once, also while down
        err = capsys.readouterr().err.splitlines()
        assert len(err) == 1, err
        assert err[0].startswith("bus lost: ") and err[0].endswith(f"reconnecting to {cfg.describe()} every 0.5 s")

        with Hub(port=hub.port) as again:  # the same port, right away (SO_REUSEADDR)
            wait_until(lambda: rb.connected, rb, timeout_s=3.0)
            assert rb.generation == 1 and rb.disconnects == 1
            err = capsys.readouterr().err.splitlines()
            assert len(err) == 1 and err[0].startswith("bus back after ") and err[0].endswith("(3 frames not sent)")
            plain2 = open_bus(BusConfig("remote", again.url))
            try:
                rb.send(frame(0x111))
                assert recv_id(plain2) == 0x111
                plain2.send(frame(0x222))
                assert recv_id(rb) == 0x222
                assert rb.frames_dropped_while_down == 3
            finally:
                close_bus(plain2)
    finally:
        rb.shutdown()
        rb.shutdown()  # idempotent
    with pytest.raises(can.CanOperationError):
        rb.send(frame(0x1))


def test_wrong_url_at_start_is_still_one_line_error() -> None:
    with pytest.raises(BusConfigError) as info:
        open_bus(BusConfig("remote", f"ws://127.0.0.1:{free_port()}/"), reconnect=True)
    assert "\n" not in str(info.value) and "connection refused" in str(info.value)


def test_shutdown_while_down_never_raises(hub: Hub, capsys: pytest.CaptureFixture[str]) -> None:
    rb = open_bus(BusConfig("remote", hub.url), reconnect=True)
    hub.close()
    wait_until(lambda: not rb.connected, rb, timeout_s=2.0)
    rb.shutdown()
    assert "Traceback" not in capsys.readouterr().err


class _FlakyBus(can.BusABC):
    """An inner bus that fails on demand, to check the retry pacing without a hub."""

    def __init__(self) -> None:
        self.fail = False
        super().__init__(channel="flaky")

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        if self.fail:
            raise OSError("adapter unplugged")
        time.sleep(timeout or 0.0)
        return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.fail:
            raise can.CanOperationError("adapter unplugged")


def test_reopen_is_tried_at_most_every_retry_interval() -> None:
    opened: list[_FlakyBus] = []
    refuse = threading.Event()

    def factory() -> _FlakyBus:
        if refuse.is_set():
            opened.append(None)  # type: ignore[arg-type]
            raise OSError("still unplugged")
        opened.append(_FlakyBus())
        return opened[-1]

    lines: list[str] = []

    class Sink:
        def write(self, text: str) -> None:
            lines.append(text)

        def flush(self) -> None:
            pass

    rb = ReconnectingBus(factory, "flaky", retry_s=0.2, stream=Sink())  # type: ignore[arg-type]
    try:
        refuse.set()
        opened[0].fail = True
        rb.send(frame(0x1))  # the failing send is the one that notices, and its frame is counted
        assert rb.disconnects == 1 and rb.frames_dropped_while_down == 1
        t0 = time.monotonic()
        while time.monotonic() - t0 < 1.0:
            assert rb.recv(0.05) is None
        attempts = len(opened) - 1
        assert 3 <= attempts <= 6, attempts  # about 1.0 s / 0.2 s, never once per recv (20 calls)
        refuse.clear()
        wait_until(lambda: rb.connected, rb, timeout_s=1.0)
        assert rb.generation == 1
        text = "".join(lines)
        assert text.count("bus lost: CanOperationError: adapter unplugged; reconnecting to flaky every 0.2 s") == 1
        assert text.count("bus back after ") == 1 and "(1 frames not sent)" in text
    finally:
        rb.shutdown()


def test_notifier_keeps_delivering_across_a_hub_restart(hub: Hub) -> None:
    rb = open_bus(BusConfig("remote", hub.url), reconnect=True)
    reader = can.BufferedReader()
    notifier = can.Notifier(rb, [reader], timeout=0.05)
    try:
        tx = open_bus(BusConfig("remote", hub.url))
        tx.send(frame(0x10))
        close_bus(tx)
        assert reader.get_message(2.0).arbitration_id == 0x10
        hub.close()
        deadline = time.monotonic() + 2.0
        while rb.connected and time.monotonic() < deadline:
            time.sleep(0.05)
        with Hub(port=hub.port) as again:
            deadline = time.monotonic() + 3.0
            while not rb.connected and time.monotonic() < deadline:
                time.sleep(0.05)
            assert rb.connected and rb.generation == 1
            tx = open_bus(BusConfig("remote", again.url))
            tx.send(frame(0x20))
            close_bus(tx)
            assert reader.get_message(2.0).arbitration_id == 0x20
    finally:
        notifier.stop()
        rb.shutdown()


def test_logger_keeps_logging_after_the_hub_comes_back(hub: Hub, tmp_path: Path) -> None:
    out = tmp_path / "bus.log"
    ready, result = threading.Event(), []

    def target() -> None:
        result.append(run_logger(BusConfig("remote", hub.url), out, ready=ready.set, stop_after_s=4.0,
                                 reconnect=True))

    t = threading.Thread(target=target, daemon=True)
    t.start()
    assert ready.wait(5.0)
    tx = open_bus(BusConfig("remote", hub.url))
    for i in range(5):
        tx.send(frame(0x100 + i))
    time.sleep(0.3)
    close_bus(tx)
    hub.close()
    time.sleep(0.3)
    with Hub(port=hub.port) as again:
        time.sleep(1.0)  # the logger retries every 0.5 s
        tx = open_bus(BusConfig("remote", again.url))
        for i in range(5):
            tx.send(frame(0x200 + i))
        time.sleep(0.3)
        close_bus(tx)
        t.join(6.0)
    assert result == [10]
    ids = [int(line.split()[2].split("#")[0], 16) for line in out.read_text().splitlines()]
    assert ids == [0x100 + i for i in range(5)] + [0x200 + i for i in range(5)]
