"""A model keeps the time base it was trained at when the ECU runs faster (``VirtualSensor.run_at``).

Why: the shipped sensors see the last 10 samples 10 ms apart. Fed every 2 ms cycle of a 500 Hz ECU,
their window would span 20 ms instead of 100 ms, and the estimate fell apart (R^2 about 0.5 in the
loop below, against 0.95 at 100 Hz).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from dbc.contract import load_contract
from ecu.calibration import EcuCalibration
from ecu.core import EcuCore
from ecu.errors import ModelError
from ecu.virtual_sensor import MODELS_DIR, SHIPPED_MODEL, VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario, SimConfig
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop
from rig.sensor.pipeline import ort_predict

TDNN = MODELS_DIR / "tdnn4" / "tdnn4.onnx"


def test_a_faster_ecu_feeds_the_window_every_nth_cycle() -> None:
    sensor = VirtualSensor.load(TDNN)
    assert sensor.cycle_s == 0.01 and sensor.window == 10
    sensor.run_at(0.002)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(80, len(sensor.input_names)))
    got = [sensor.estimate(row) for row in x]
    span = 9 * 5  # the oldest sample is 45 cycles of 2 ms back
    assert not any(e.valid.any() for e in got[:span]) and all(e.valid.all() for e in got[span:])
    windows = np.array([x[k - span:k + 1:5].reshape(-1) for k in range(span, 80)])
    np.testing.assert_allclose(np.array([e.zu_dot for e in got[span:]]), ort_predict(TDNN, windows), atol=1e-5)
    sensor.reset()
    assert not sensor.estimate(x[0]).valid.any()  # the history is forgotten, as at the model's own rate


def test_the_ecu_at_500_hz_estimates_as_well_as_at_100_hz() -> None:
    """The shipped sensor in the loop (untuned linear skyhook, cleats at 20 km/h), scored after 2 s."""
    r2 = {rate: _in_loop_r2(rate) for rate in (100.0, 500.0)}
    assert r2[100.0].min() > 0.9
    assert r2[500.0].min() > 0.85 and np.all(r2[100.0] - r2[500.0] < 0.06), r2  # fed every cycle: 0.46-0.53


def _in_loop_r2(rate: float, duration_s: float = 6.0) -> np.ndarray:
    sim = Simulator(make_road("cleats", length_m=road_length_for(20.0, duration_s)),
                    Scenario(speed_kmh=20.0, duration_s=duration_s, damper_mode="semi-active"),
                    config=SimConfig(output_rate_hz=rate))
    core = EcuCore(VirtualSensor.load(SHIPPED_MODEL), "skyhook-linear", cal=replace(EcuCalibration(), cycle_s=1 / rate))
    estimates = []
    cycle = core.cycle
    core.cycle = lambda signals: estimates.append((out := cycle(signals)).estimates_mps) or out  # type: ignore[method-assign]
    res = run_closed_loop(sim, core, load_contract(), round(duration_s * rate))
    est = np.array(estimates)[round(2 * rate):]
    truth = np.column_stack([res[f"zu_dot_{c}"] for c in ("fl", "fr", "rl", "rr")])[round(2 * rate):len(estimates)]
    return 1 - ((est - truth) ** 2).sum(0) / ((truth - truth.mean(0)) ** 2).sum(0)


def test_rates_that_are_not_a_whole_multiple_are_refused_in_one_line() -> None:
    sensor = VirtualSensor.load(TDNN)
    for cycle_s in (0.003, 0.02):
        with pytest.raises(ModelError, match="whole multiple") as err:
            sensor.run_at(cycle_s)
        assert "\n" not in str(err.value)
    with pytest.raises(ModelError, match="whole multiple"):
        EcuCore(sensor, "skyhook-linear", cal=replace(EcuCalibration(), cycle_s=1 / 250))


def _recurrent(path: Path, cycle_s: str | None = None) -> Path:
    names = ["accel_z", "roll_rate", "pitch_rate"]
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["features", "W"], ["zu_dot"]), helper.make_node("Identity", ["state_in"],
                                                                                     ["state_out"])],
        "tiny_gru", [helper.make_tensor_value_info("features", TensorProto.FLOAT, [1, 3]),
                     helper.make_tensor_value_info("state_in", TensorProto.FLOAT, [1, 2])],
        [helper.make_tensor_value_info("zu_dot", TensorProto.FLOAT, [1, 4]),
         helper.make_tensor_value_info("state_out", TensorProto.FLOAT, [1, 2])],
        initializer=[numpy_helper.from_array(np.ones((3, 4), dtype=np.float32), "W")])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    helper.set_model_props(model, {"input_names": json.dumps(names), **({"cycle_s": cycle_s} if cycle_s else {})})
    onnx.save(model, str(path))
    return path


def test_a_recurrent_model_runs_at_its_own_rate_only(tmp_path: Path) -> None:
    sensor = VirtualSensor.load(_recurrent(tmp_path / "r.onnx"))
    assert sensor.state_size == 2
    sensor.run_at(0.01)  # its own rate: fine
    with pytest.raises(ModelError, match="recurrent model runs at its own rate"):
        sensor.run_at(0.002)
    fast = VirtualSensor.load(_recurrent(tmp_path / "f.onnx", cycle_s="0.002"))
    fast.run_at(0.002)
    assert fast.cycle_s == 0.002
    for bad in ("ten ms", "0"):
        with pytest.raises(ModelError, match="cycle_s"):
            VirtualSensor.load(_recurrent(tmp_path / "b.onnx", cycle_s=bad))


def test_ecu_run_at_a_rate_the_model_cannot_follow_exits_with_one_line() -> None:
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "ecu", "run", "--rate", "250", "--interface", "virtual",
                          "--channel", "rate-test"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().count("\n") == 0 and "whole multiple" in out.stderr and "READY" not in out.stdout
