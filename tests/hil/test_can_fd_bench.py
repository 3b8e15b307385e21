"""The bench on the CAN FD contract: hub, logger, ECU and plant as separate processes at 500 Hz.

1. Lock-step over the hub on dbc/suspension_fd.dbc gives the record the classic contract gives at the
   same rate (the same signals and scales, so the same quantisation): equal within 1e-9, although
   every cycle carries three FD frames instead of twelve classic ones.
2. The candump log holds FD frames with bit-rate switch (``##1``), read back by python-can's
   LogReader, one of each message per step, and ``rig decode --dbc`` decodes them.
3. ``rig run --mode realtime`` runs at 500 Hz on it (the miss rate is a benchmark's figure:
   benchmarks/can_timing.py --fd-only; here only that the run completes with the ECU in control).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

from plant.sim_result import read_parquet
from rig.bench.run import BenchOptions, run_bench

FD_DBC = Path(__file__).resolve().parents[2] / "dbc" / "suspension_fd.dbc"
DURATION_S = 2.0
RATE_HZ = 500.0
MODEL = str(Path(__file__).resolve().parents[2] / "ecu" / "models" / "hybrid")
"""Not the default sensor: over these 2 s the shipped hybrid-preview holds the untuned linear skyhook at its
0.3 A floor (at 100 Hz too: the cleats come later), so the records would be equal, but trivially; with
``hybrid`` the law moves the dampers, which makes the equality of the two contracts' records a test of the
control loop too."""


def _bench(tmp: Path, name: str, **kw):
    record = tmp / f"{name}.parquet"
    outcome = run_bench(BenchOptions(road="cleats", speed_kmh=20.0, duration_s=DURATION_S,
                                     controller="skyhook-linear", model=MODEL, record=str(record), **kw))
    assert outcome.ok, (outcome.error, outcome.plant_summary)
    return outcome, read_parquet(record)


@pytest.fixture(scope="module")
def fd_run(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("fd")
    outcome, record = _bench(tmp, "fd", dbc=str(FD_DBC), log=str(tmp / "fd.log"))  # 500 Hz: the DBC's rate
    return outcome, record, tmp / "fd.log"


def test_lockstep_on_fd_equals_the_classic_contract_at_the_same_rate(fd_run, tmp_path: Path) -> None:
    outcome, fd, _log = fd_run
    _classic_outcome, classic = _bench(tmp_path, "classic", rate_hz=RATE_HZ)
    assert len(fd) == len(classic) == round(DURATION_S * RATE_HZ)
    assert fd.names == classic.names
    worst = max(float(np.max(np.abs(fd[n] - classic[n]))) for n in fd.names)
    assert worst <= 1e-9
    assert np.ptp(fd["applied_current_fl"][200:]) > 0.05  # the law moved the dampers, at 500 Hz
    assert outcome.ecu["state_cycles"].get("ACTIVE", 0) >= 0.95 * len(fd)


def test_the_log_holds_fd_frames_and_decodes(fd_run) -> None:
    _outcome, fd, log = fd_run
    frames = list(can.LogReader(str(log)))
    by_id: dict[int, int] = {}
    for m in frames:
        assert m.is_fd and m.bitrate_switch, m
        by_id[m.arbitration_id] = by_id.get(m.arbitration_id, 0) + 1
    steps = len(fd)
    assert set(by_id) == {0x100, 0x110, 0x300}
    assert by_id[0x110] == by_id[0x300] == steps - 1  # one sensor frame (the sync) and one truth frame a step
    assert by_id[0x100] == steps - 1  # one ECU frame a cycle: command, status and estimates together
    assert {len(m.data) for m in frames if m.arbitration_id == 0x110} == {48}
    out = subprocess.run([sys.executable, "-m", "rig", "decode", str(log), "--dbc", str(FD_DBC)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert len(lines) == len(frames) and not any("INVALID" in line for line in lines)
    assert any("ECU_CONTROL mode: current, state: ACTIVE" in line for line in lines)


def test_rig_run_in_real_time_at_500_hz_on_fd(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "rig", "run", "--road", "cleats", "--speed", "20", "--duration", "3",
                          "--mode", "realtime", "--dbc", str(FD_DBC)], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    assert "steps 1500" in out.stdout, out.stdout
    assert "ECU states: ACTIVE" in out.stdout
