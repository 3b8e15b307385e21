"""Past-the-thesis sensors: windows, the temporal model in the ECU, the Kalman baseline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ecu.virtual_sensor import VirtualSensor
from rig.sensor import kalman as kalman
from rig.sensor.dataset import DatasetSpec, build_dataset
from rig.sensor.metrics import r2

torch = pytest.importorskip("torch")

from rig.sensor.models import ModelSpec, export, train_random_split, windowed  # noqa: E402
from rig.sensor.pipeline import ort_predict  # noqa: E402
from rig.sensor.train import TrainConfig  # noqa: E402


@pytest.fixture(scope="module")
def data() -> dict:
    return build_dataset(DatasetSpec(roads=("parallel", "cleats"), speeds_kmh=(20.0,), seed=5))


def test_windows_follow_time_and_never_cross_scenarios(data: dict) -> None:
    x, ends = windowed(data, ("accel_z", "pitch_rate"), 5)
    n0, n1 = (np.sum(data["scenario"] == s) for s in (0, 1))
    assert x.shape == (n0 - 4 + n1 - 4, 10)
    first_end = ends[0]
    assert first_end == 4
    np.testing.assert_array_equal(x[0, 0::2], data["accel_z"][0:5])  # oldest first
    second = np.flatnonzero(ends == n0 + 4)[0]  # the first window of scenario 1 starts at its first row
    np.testing.assert_array_equal(x[second, 0::2], data["accel_z"][n0:n0 + 5])


def test_a_stride_keeps_every_nth_window_of_each_scenario_from_its_first(data: dict) -> None:
    """``stride`` thins the windows (rig train --corpus --stride); each kept one is the full window there."""
    x, ends = windowed(data, ("accel_z", "pitch_rate"), 5)
    x3, ends3 = windowed(data, ("accel_z", "pitch_rate"), 5, stride=3)
    first = np.flatnonzero(np.diff(data["scenario"][ends]) != 0)[0] + 1  # the first window of scenario 1
    keep = np.concatenate([np.arange(0, first, 3), np.arange(first, ends.size, 3)])
    np.testing.assert_array_equal(ends3, ends[keep])
    np.testing.assert_array_equal(x3, x[keep])
    n0, n1 = (np.sum(data["scenario"] == s) for s in (0, 1))
    assert ends3.size == -(-(n0 - 4) // 3) + -(-(n1 - 4) // 3)
    with pytest.raises(ValueError, match="stride"):
        windowed(data, ("accel_z",), 5, stride=0)


def test_temporal_model_runs_in_the_ecu_with_its_own_history(data: dict, tmp_path: Path) -> None:
    spec = ModelSpec("tdnn4", window=4, hidden=(32, 16))
    w, rows = train_random_split(data, spec, TrainConfig(hidden=(32, 16), epochs=5))
    assert len(rows) == 4
    path = export(w, spec, tmp_path, {"dataset_hash": "test"})
    sensor = VirtualSensor.load(path)
    assert sensor.window == 4 and len(sensor.input_names) == 12
    x, _ = windowed(data, sensor.input_names, 4)
    batch = ort_predict(path, x[:50])
    seq = []
    rows_in_order = np.column_stack([data[n] for n in sensor.input_names])[:53]
    for k, row in enumerate(rows_in_order):
        est = sensor.estimate(row)
        assert est.valid.all() == (k >= 3)  # invalid until the window is full
        if k >= 3:
            seq.append(est.zu_dot)
    np.testing.assert_allclose(np.array(seq), batch, atol=1e-5)
    bad = rows_in_order[10].copy()
    bad[2] = np.nan
    assert not sensor.estimate(bad).valid.any()
    assert not sensor.estimate(rows_in_order[11]).valid.any()  # a gap empties the history


def test_kalman_baseline_is_stable_and_informative(data: dict) -> None:
    for i in range(4):
        Ad, K, C = kalman.steady_state_filter(kalman.QuarterCar.corner(kalman.VehicleParams(), i), 0.3)
        closed = (np.eye(4) - K @ C) @ Ad
        assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
    est = kalman.estimate(data, 0.3)
    for i, c in enumerate(("rl", "rr"), start=2):
        assert r2(data[f"zu_dot_{c}"], est[:, i]) > 0.5
