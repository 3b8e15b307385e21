"""The logger process on the hub: complete candump -l / ASC files after SIGTERM or SIGINT."""

from __future__ import annotations

import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from dbc.bus.config import BusConfig, close_bus, open_bus
from rig.bench.hub import Hub
from rig.bench.logger import READY_PREFIX, CandumpWriter, CanLogError, run_logger

CANDUMP_LINE = re.compile(r"^\(\d+\.\d{6}\) \S+ [0-9A-F]{3}#[0-9A-F]*$")


def frames(n: int) -> list[can.Message]:
    """Standard IDs over the whole 11-bit range, payloads of 0..8 bytes."""
    return [can.Message(arbitration_id=(i * 37) % 0x800, data=bytes((i + k) % 256 for k in range(i % 9)),
                        is_extended_id=False) for i in range(n)]


class Logger:
    """``python -m rig.bench.logger`` as a child process, with its stdout read on a thread."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "rig.bench.logger", *args], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_ready(self, timeout_s: float = 10.0) -> str:
        line = self.lines.get(timeout=timeout_s)
        assert line.startswith(READY_PREFIX), line
        return line

    def stop(self, sig: signal.Signals) -> tuple[int, str]:
        self.proc.send_signal(sig)
        self.proc.wait(timeout=10)
        assert self.proc.stderr is not None
        return self.proc.returncode, self.proc.stderr.read()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def hub() -> Iterator[Hub]:
    with Hub() as h:
        yield h


def log_from_hub(hub: Hub, out: Path, sig: signal.Signals, sent: list[can.Message]) -> None:
    logger = Logger("--interface", "remote", "--channel", hub.url, "--out", str(out))
    try:
        logger.wait_ready()
        tx = open_bus(BusConfig("remote", hub.url))
        try:
            for m in sent:
                tx.send(m)
            time.sleep(0.5)
            t0 = time.monotonic()
            rc, err = logger.stop(sig)
        finally:
            close_bus(tx)
        assert rc == 0, err
        assert err == ""
        assert time.monotonic() - t0 < 3.0
    finally:
        logger.kill()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_candump_log_is_complete_after_signal(hub: Hub, tmp_path: Path, sig: signal.Signals) -> None:
    out = tmp_path / "not" / "yet" / "there" / "bus.log"  # missing folders are created
    sent = frames(500)
    log_from_hub(hub, out, sig, sent)
    lines = out.read_text().splitlines()
    assert len(lines) == 500
    bad = [ln for ln in lines if not CANDUMP_LINE.match(ln)]
    assert not bad, bad[:3]
    assert lines[0].split()[1] == "vcan0"
    back = list(can.CanutilsLogReader(out))
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == [(m.arbitration_id, bytes(m.data)) for m in sent]
    stamps = [m.timestamp for m in back]
    assert stamps == sorted(stamps) and abs(stamps[0] - time.time()) < 60.0


def test_asc_log_reads_back(hub: Hub, tmp_path: Path) -> None:
    out = tmp_path / "bus.asc"
    sent = frames(200)
    log_from_hub(hub, out, signal.SIGTERM, sent)
    back = list(can.ASCReader(out))
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == [(m.arbitration_id, bytes(m.data)) for m in sent]


def test_unsupported_extension_is_one_line_listing_the_supported(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "rig.bench.logger", "--interface", "virtual",
                           "--out", str(tmp_path / "bus.xyz")], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert ".xyz" in lines[0] and ".log" in lines[0] and ".asc" in lines[0] and ".blf" in lines[0]
    assert not (tmp_path / "bus.xyz").exists()


def test_closed_hub_is_one_line_and_no_file(tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.run([sys.executable, "-m", "rig.bench.logger", "--interface", "remote", "--channel",
                           f"ws://127.0.0.1:{port}/", "--out", str(tmp_path / "bus.log")],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr and str(port) in lines[0]
    assert not (tmp_path / "bus.log").exists()


def run_in_thread(cfg: BusConfig, out: Path, stop_after_s: float
                  ) -> tuple[threading.Event, threading.Thread, list[object]]:
    """run_logger on a thread (no signal handlers there); the result list gets its count or its error."""
    ready, result = threading.Event(), []

    def target() -> None:
        try:
            result.append(run_logger(cfg, out, ready=ready.set, stop_after_s=stop_after_s))
        except Exception as exc:  # handed to the test thread
            result.append(exc)
            ready.set()

    t = threading.Thread(target=target, daemon=True)
    t.start()
    return ready, t, result


@pytest.mark.parametrize(("name", "channel_tail"), [("bus.log.gz", ""), ("bus.blf", ""), ("bus.blf", "e664493"),
                                                   ("bus.asc", "9999999")])
def test_in_process_stop_after(tmp_path: Path, name: str, channel_tail: str) -> None:
    # a channel name ending in a long digit run does not fit BLF's 16-bit channel number
    cfg = BusConfig("virtual", f"log-{uuid.uuid4().hex}-{channel_tail}")
    out = tmp_path / name
    ready, thread, result = run_in_thread(cfg, out, stop_after_s=0.5)
    assert ready.wait(5.0)
    tx = open_bus(cfg)
    try:
        sent = frames(100)
        for m in sent:
            tx.send(m)
        thread.join(5.0)
    finally:
        close_bus(tx)
    assert result == [100]
    back = list(can.LogReader(out))
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == [(m.arbitration_id, bytes(m.data)) for m in sent]


def test_bus_lost_mid_run_keeps_the_file(tmp_path: Path) -> None:
    out = tmp_path / "bus.log"
    with Hub() as hub:
        ready, thread, result = run_in_thread(BusConfig("remote", hub.url), out, stop_after_s=10.0)
        assert ready.wait(5.0)
        tx = open_bus(BusConfig("remote", hub.url))
        for m in frames(10):
            tx.send(m)
        time.sleep(0.3)
    close_bus(tx)
    thread.join(5.0)
    assert len(result) == 1 and isinstance(result[0], CanLogError), result
    assert "lost after 10 frames" in str(result[0]) and "\n" not in str(result[0])
    assert len(out.read_text().splitlines()) == 10


def test_candump_writer_formats_like_candump(tmp_path: Path) -> None:
    out = tmp_path / "f.log"
    w = CandumpWriter(out, device="can0")
    w.on_message_received(can.Message(timestamp=1700000000.1234564, arbitration_id=0x123, data=b"\xde\xad\xbe\xef",
                                      is_extended_id=False))
    w.on_message_received(can.Message(timestamp=1699999999.0, arbitration_id=0x1ABCDEF, data=b"",
                                      is_extended_id=True))  # earlier: repeats the last stamp
    w.on_message_received(can.Message(timestamp=1700000001.0, arbitration_id=0x7FF, is_remote_frame=True,
                                      is_extended_id=False))
    w.on_message_received(can.Message(timestamp=1700000002.0, arbitration_id=0x10, data=bytes(12), is_fd=True,
                                      bitrate_switch=True, is_extended_id=False))
    w.stop()
    assert out.read_text().splitlines() == [
        "(1700000000.123456) can0 123#DEADBEEF",
        "(1700000000.123456) can0 01ABCDEF#",
        "(1700000001.000000) can0 7FF#R",
        "(1700000002.000000) can0 010##1" + "00" * 12,
    ]
    back = list(can.CanutilsLogReader(out))
    assert back[1].is_extended_id and back[2].is_remote_frame and back[3].is_fd and back[3].bitrate_switch
