"""benchmarks/can_timing.py's one-process row: it runs and reports what its printed line reads.

The benchmark prints figures and asserts none (the machine is shared); this only checks that the
row's code path works, since nothing else runs it.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.can_timing import line, over_virtual
from ecu.virtual_sensor import SHIPPED_MODEL
from tests.onnx_factory import wheel_speed_model


@pytest.mark.parametrize("sensor", ["test", "shipped"])
def test_over_virtual_reports_latency_and_wall_time(tmp_path: Path, sensor: str) -> None:
    """The benchmark's default is the shipped sensor (its filter, preview and guard each cycle); --model test the
    crude linear one the earlier figures were taken with."""
    model = wheel_speed_model(tmp_path / "vs.onnx") if sensor == "test" else Path(SHIPPED_MODEL)
    s = over_virtual(model, 1.0)
    assert s["steps"] == 100
    assert s["wall_time_s"] > 0
    assert 0 < s["latency_p50_us"] <= s["latency_p99_us"]
    text = line("lock-step, virtual, one process, 100 Hz", s, 1.0)
    assert "x real time" in text and "latency p50" in text


def test_busy_loops_spin_inside_the_block_and_die_with_it_or_with_their_parent(tmp_path: Path) -> None:
    import subprocess
    import sys
    import time

    from benchmarks.machine import BusyLoops

    with BusyLoops(1) as busy:
        (p,) = busy.procs
        time.sleep(0.2)
        assert p.poll() is None  # spinning
    assert p.poll() is not None
    # a parent that is killed takes its busy loops with it (the kernel's parent-death signal)
    root = str(Path(__file__).resolve().parents[1])
    script = (f"import sys, time; sys.path.insert(0, {root!r}); from benchmarks.machine import BusyLoops\n"
              "b = BusyLoops(1).__enter__(); print(b.procs[0].pid, flush=True); time.sleep(60)")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait()

    def spinning() -> bool:  # gone, or a zombie nobody reaped yet, is not spinning
        try:
            return Path(f"/proc/{child}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    deadline = time.time() + 5
    while time.time() < deadline and spinning():
        time.sleep(0.05)
    assert not spinning()
