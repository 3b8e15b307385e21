"""Where a lock-step step's time goes, measured over a real hub with plant and ECU as processes.

The plant's and the ECU's traces (``--trace``) join on every step but the last; every hop is causal
(no mark before the one it follows: the marks are one machine's wall clock, and each node marks before
it writes), the hops add up to the step, and the plant refuses a trace in real time in one line.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from rig.bench.hop_breakdown import join_files
from rig.bench.run import BenchOptions, run_bench


def test_a_lockstep_run_traced_hop_by_hop(tmp_path):
    traces = tmp_path / "traces"
    out = run_bench(BenchOptions(road="cleats", speed_kmh=20.0, duration_s=2.0, controller="skyhook-linear",
                                 trace_dir=str(traces), log=str(tmp_path / "bus.log")))
    assert out.ok, out.error
    h = join_files(traces / "plant_trace.csv", traces / "ecu_trace.csv")
    assert h.steps.tolist() == list(range(199))  # 200 steps; the last has no next start
    for name, d in h.hops.items():
        assert np.all(d >= 0.0), (name, float(d.min()))
    assert sum(h.hops.values()) == pytest.approx(h.step_s, rel=1e-9, abs=2e-6)  # the CSV keeps microseconds
    assert np.all(h.step_s < 1.0)


def test_the_plant_refuses_a_trace_in_real_time(tmp_path):
    p = subprocess.run([sys.executable, "-m", "plant", "run", "--road", "cleats", "--speed", "20", "--mode",
                        "realtime", "--duration", "1", "--trace", str(tmp_path / "t.csv"), "--interface", "virtual"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "lock-step steps only" in p.stderr and "Traceback" not in p.stderr


def test_rig_run_trace_prints_the_hops_and_refuses_real_time(tmp_path):
    run = [sys.executable, "-m", "rig", "run", "--road", "cleats", "--speed", "20", "--duration", "2",
           "--trace", str(tmp_path / "tr")]
    p = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert "hub's write, ECU wakes and reads" in p.stdout and "199 steps joined" in p.stdout
    assert (tmp_path / "tr" / "plant_trace.csv").is_file() and (tmp_path / "tr" / "ecu_trace.csv").is_file()
    p = subprocess.run([*run, "--mode", "realtime"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and "lock-step steps only" in p.stderr
