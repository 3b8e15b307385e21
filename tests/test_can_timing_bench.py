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
