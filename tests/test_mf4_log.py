"""ASAM MDF 4 bus logs: ``rig log --out run.mf4`` beside a candump log of the same bus.

Two ``rig log`` processes on one hub, one writing candump, one MF4 (python-can's MF4Writer on
asammdf), get the same contract frames and a SIGINT. The MF4 file read back by asammdf and by
``can.LogReader`` must equal the candump log frame by frame (IDs, bytes, timestamps to the
candump's microsecond), and ``rig decode`` must print the same decoded lines from both.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest

from common.deferred_mf4 import enable_mf4
from dbc.bus.config import BusConfig, close_bus, open_bus
from dbc.codec import Transmitter
from dbc.contract import default_contract
from rig.bench.hub import Hub
from rig.bench.logger import READY_PREFIX

pytestmark = pytest.mark.skipif(not enable_mf4(), reason="asammdf is not installed")


def _rig_log(url: str, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "rig", "log", "--interface", "remote", "--channel", url,
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _contract_frames(n: int) -> list[can.Message]:
    """Frames of the contract's messages with counters and CRCs, as the nodes send them."""
    contract, tx = default_contract(), Transmitter(default_contract())
    out = []
    for i in range(n):
        spec = contract.messages[i % len(contract.messages)]
        values = {s.name: s.minimum + (s.maximum - s.minimum) * ((i * 7) % 11) / 10 for s in spec.signals}
        frame_id, data = tx.frame(spec.name, values)
        out.append(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
    return out


@pytest.fixture
def logs(tmp_path: Path) -> tuple[Path, Path]:
    log, mf4 = tmp_path / "run.log", tmp_path / "run.mf4"
    with Hub("127.0.0.1", 0) as hub:
        procs = [_rig_log(hub.url, log), _rig_log(hub.url, mf4)]
        try:
            for p in procs:
                line = p.stdout.readline()  # type: ignore[union-attr]
                assert line.startswith(READY_PREFIX), line + p.stderr.read()  # type: ignore[union-attr]
            bus = open_bus(BusConfig("remote", hub.url))
            try:
                for msg in _contract_frames(300):
                    bus.send(msg)
                    time.sleep(0.001)
                time.sleep(0.5)
            finally:
                close_bus(bus)
            for p in procs:
                p.send_signal(signal.SIGINT)
            for p in procs:
                assert p.wait(30) == 0, p.stderr.read()  # type: ignore[union-attr]
                assert re.search(r"logged 300 frames", p.stdout.read())  # type: ignore[union-attr]
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
    return log, mf4


def test_mf4_read_by_python_can_and_asammdf_equals_the_candump_log(logs: tuple[Path, Path]) -> None:
    from asammdf import MDF

    log, mf4 = logs
    ref = list(can.LogReader(str(log)))
    got = list(can.LogReader(str(mf4)))
    assert len(ref) == len(got) == 300
    for a, b in zip(ref, got, strict=True):
        assert (a.arbitration_id, bytes(a.data), a.is_extended_id) == (b.arbitration_id, bytes(b.data),
                                                                       b.is_extended_id)
        assert abs(a.timestamp - b.timestamp) <= 1e-6  # candump keeps microseconds

    mdf = MDF(str(mf4))
    ids = mdf.get("CAN_DataFrame.ID")
    data = mdf.get("CAN_DataFrame.DataBytes")
    start = mdf.header.start_time.timestamp()
    assert [int(i) for i in ids.samples] == [m.arbitration_id for m in ref]
    assert [bytes(d[:len(m.data)]) for d, m in zip(data.samples, ref, strict=True)] == [bytes(m.data) for m in ref]
    assert max(abs(start + t - m.timestamp) for t, m in zip(ids.timestamps, ref, strict=True)) <= 1e-6


def test_rig_decode_prints_the_same_frames_from_mf4_and_candump(logs: tuple[Path, Path]) -> None:
    log, mf4 = logs

    def decoded(path: Path) -> list[str]:
        proc = subprocess.run([sys.executable, "-m", "rig", "decode", str(path)], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, proc.stderr
        return [re.sub(r"^\(\d+\.\d+\) ", "", line) for line in proc.stdout.splitlines()]

    from_log, from_mf4 = decoded(log), decoded(mf4)
    assert len(from_log) == 300 and from_log == from_mf4
    assert all(" INVALID " not in line for line in from_log)  # counters and CRCs intact in both
    assert any(": " in line and " A" in line for line in from_log)  # units printed (current_fl: ... A)


def test_importing_the_project_does_not_load_asammdf() -> None:
    code = "import sys, dbc.codec, rig.bench.logger; print(sys.modules.get('asammdf') is None, 'can' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout.split()
    assert out == ["True", "True"]
