"""The inputs the ECU derives itself (its last command, the quarter-car filter): the same in the ECU as offline.

A model trained on corpus columns must see in the ECU exactly what it saw in training, so the
cycle-by-cycle computation of ecu/derived_inputs.py is checked against the offline one on a real
closed loop, and the ECU's filter against the offline Kalman baseline.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ecu.derived_inputs import (
    COMMAND_INPUTS,
    KF_INPUTS,
    RIPPLE_INPUTS,
    DerivedInputs,
    derived_columns,
    wheel_speed_ripple,
)
from ecu.quarter_car_filter import QuarterCarCalibration, QuarterCarFilter
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from plant.vehicle_params import VehicleParams
from tests.ecu_loop import ecu_against_offline, tiny_residual_model


def test_the_filter_calibration_is_the_reference_vehicle() -> None:
    from rig.sensor.kalman import QuarterCar

    qc, vp = QuarterCarCalibration(), VehicleParams()
    for i in range(4):
        ref = QuarterCar.corner(vp, i)
        assert qc.sprung_kg[i] == pytest.approx(ref.sprung_kg, rel=1e-12)
        assert (qc.unsprung_kg[i], qc.spring_npm[i], qc.damping_nspm[i], qc.tyre_npm[i]) == (
            ref.unsprung_kg, ref.spring_npm, ref.damping_nspm, ref.tyre_npm)


def test_the_ecu_filter_equals_the_offline_kalman_baseline() -> None:
    from rig.sensor import kalman

    res = Simulator(make_road("cleats", length_m=road_length_for(20.0, 12.0)),
                    Scenario(speed_kmh=20.0, duration_s=12.0)).run()
    data = {n: res[n] for n in res.names} | {"scenario": np.zeros(len(res), dtype=np.int64)}
    offline = kalman.estimate(data, QuarterCarCalibration().road_noise)
    ecu = QuarterCarFilter().run(res["accel_z"], res["roll_rate"], res["pitch_rate"])
    np.testing.assert_allclose(ecu, offline, rtol=0, atol=1e-9)
    truth = np.column_stack([res[f"zu_dot_{c}"] for c in ("fl", "fr", "rl", "rr")])
    assert np.corrcoef(ecu[:, 0], truth[:, 0])[0, 1] > 0.5  # a real estimate, not zeros


def test_a_whole_run_of_the_filter_equals_stepping_it_cycle_by_cycle() -> None:
    """``run`` (training data) builds every cycle's measurements at once; the ECU steps. Same estimates."""
    rng = np.random.default_rng(4)
    a, p, q = (np.cumsum(rng.normal(scale=s, size=3000)) for s in (0.5, 0.01, 0.01))
    f = QuarterCarFilter()
    stepped = np.array([f.step(float(x), float(y), float(z)) for x, y, z in zip(a, p, q, strict=True)])
    whole = QuarterCarFilter().run(a, p, q)
    assert whole.shape == (3000, 4) and np.abs(stepped).max() > 0.1
    np.testing.assert_allclose(whole, stepped, rtol=0, atol=1e-12 * np.abs(stepped).max())
    np.testing.assert_array_equal(f.run(a[:10], p[:10], q[:10]), whole[:10])  # from rest each time


def test_the_ecu_feeds_a_model_what_it_was_trained_on(tmp_path: Path) -> None:
    inputs = ("accel_z", "roll_rate", "pitch_rate", "wheel_speed_fl", *COMMAND_INPUTS, *KF_INPUTS)
    path = tiny_residual_model(tmp_path / "tiny.onnx", inputs, seed=3)
    ecu, offline, _, applied, core = ecu_against_offline(path)
    assert not set(core.required_signals) & set(COMMAND_INPUTS + KF_INPUTS)  # derived, not waited for on the bus
    assert len({tuple(np.round(a, 6)) for a in applied}) > 10  # the law moved the currents
    ok = np.isfinite(offline).all(axis=1)
    assert ok.sum() == 299 and np.isfinite(ecu[ok]).all()
    np.testing.assert_allclose(ecu[ok], offline[ok], rtol=0, atol=1e-5)  # float32 inside the graph


def test_a_model_names_the_filter_it_was_trained_on_and_the_ecu_runs_that_one(tmp_path: Path) -> None:
    """The filter's estimate is an input: a model trained with a filter that assumes more acceleration noise
    (``rig train --filter-accel-std``) must be fed that filter in the ECU and offline, not the default."""
    from ecu.derived_inputs import FILTER_ACCEL_STD_KEY, filter_calibration

    inputs = ("accel_z", "roll_rate", "pitch_rate", *KF_INPUTS)
    plain = tiny_residual_model(tmp_path / "plain.onnx", inputs, seed=5)
    tuned = tiny_residual_model(tmp_path / "tuned.onnx", inputs, seed=5, metadata={FILTER_ACCEL_STD_KEY: "1.2"})
    ecu, offline, _, _, core = ecu_against_offline(tuned)
    assert core.derived._kf.qc.accel_std_mps2 == 1.2
    guard = core.guard  # its cross-check reuses the filter the model reads (its limit was measured on that one)
    last_ref = guard._ref[(guard._k - 1) % guard.cfg.window_cycles]
    np.testing.assert_array_equal(last_ref, core.derived._kf._state[3::4])
    ok = np.isfinite(offline).all(axis=1)
    np.testing.assert_allclose(ecu[ok], offline[ok], rtol=0, atol=1e-5)
    default_ecu = ecu_against_offline(plain)[0]
    assert np.abs(ecu[ok] - default_ecu[ok]).max() > 1e-3  # the same weights, another filter: other estimates
    assert filter_calibration({}) == QuarterCarCalibration()


def test_a_malformed_filter_setting_fails_at_load_in_one_line(tmp_path: Path) -> None:
    import subprocess
    import sys

    from ecu.derived_inputs import FILTER_ACCEL_STD_KEY
    from ecu.errors import ModelError
    from ecu.virtual_sensor import VirtualSensor

    for raw in ("abc", "inf", "0", "-1"):
        path = tiny_residual_model(tmp_path / "bad.onnx", ("accel_z", *KF_INPUTS), seed=1,
                                   metadata={FILTER_ACCEL_STD_KEY: raw})
        with pytest.raises(ModelError, match=f"bad.onnx: metadata '{FILTER_ACCEL_STD_KEY}' must be a positive"):
            VirtualSensor.load(path)
    listing = subprocess.run([sys.executable, "-m", "ecu", "inputs", "--model", str(path)],
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode != 0 and len(listing.stderr.strip().splitlines()) == 1
    assert FILTER_ACCEL_STD_KEY in listing.stderr and "Traceback" not in listing.stderr


def test_a_filter_that_assumes_more_acceleration_noise_passes_less_of_the_differenced_gyro_noise() -> None:
    """Why the setting exists: the rates' white noise, differenced at 100 Hz, reaches each corner's
    acceleration measurement about 40 times as large as the accelerometer's own (docs/virtual-sensor.md)."""
    from dataclasses import replace

    rng = np.random.default_rng(8)
    n = 4000
    a, p, q = np.zeros(n), rng.normal(0, 0.0017, n), rng.normal(0, 0.0017, n)  # a still car, noisy gyros
    default = QuarterCarFilter().run(a, p, q)
    wary = QuarterCarFilter(qc=replace(QuarterCarCalibration(), accel_std_mps2=1.2)).run(a, p, q)
    rms = [float(np.sqrt(np.mean(x[500:] ** 2))) for x in (default, wary)]
    assert rms[1] < 0.7 * rms[0] and rms[0] > 1e-2  # measured: 0.035 against 0.055 m/s


def test_the_residual_graph_adds_the_filter_estimate_back(tmp_path: Path) -> None:
    import onnxruntime as ort

    from rig.sensor.corpus_train import predict_weights
    from rig.sensor.export import mlp_to_onnx, save_onnx
    from rig.sensor.train import MlpWeights

    rng = np.random.default_rng(1)
    w = MlpWeights(rng.normal(size=6), 1 + rng.random(6), ((rng.normal(size=(6, 5)), rng.normal(size=5)),
                                                           (rng.normal(size=(5, 2)), rng.normal(size=2))))
    names = ("a", "b", "c", "d", "e", "f")
    path = save_onnx(mlp_to_onnx(w, names, ["y0", "y1"], residual_of=[4, 1]), tmp_path / "r.onnx")
    x = rng.normal(size=(7, 6))
    got = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(
        None, {"features": x.astype(np.float32)})[0]
    np.testing.assert_allclose(got, predict_weights(w, x, [4, 1]), atol=1e-4)
    np.testing.assert_allclose(predict_weights(w, x, [4, 1]) - w.predict(x), x[:, [4, 1]], atol=1e-12)


def test_derived_inputs_are_none_without_the_imu() -> None:
    d = DerivedInputs((*KF_INPUTS, "vehicle_speed_wheels"))
    got = d.update({"accel_z": None, "roll_rate": 0.0, "pitch_rate": 0.0}, np.full(4, 0.8))
    assert all(got[k] is None for k in KF_INPUTS) and got["vehicle_speed_wheels"] is None
    assert got["command_current_fl"] == 0.8
    full = derived_columns({"accel_z": np.zeros(3), "roll_rate": np.zeros(3), "pitch_rate": np.zeros(3),
                            **{f"wheel_speed_{c}": np.full(3, 10.0) for c in ("fl", "fr", "rl", "rr")},
                            **{f"command_current_{c}": np.full(3, 0.5) for c in ("fl", "fr", "rl", "rr")}})
    np.testing.assert_allclose(full["vehicle_speed_wheels"], 3.6)


def test_the_wheel_speed_ripple_is_the_same_each_cycle_as_offline_and_carries_the_road() -> None:
    """The ripple a model reads is one and the same in training and in the ECU, and it is the road's: on
    cleats the wheels' speeds move by per-mille, on a road 0.1 mm high they do not."""
    spread = {}
    for road in ("cleats", "waves:wavelength_m=15,amplitude_m=0.0001"):
        res = Simulator(make_road(road, length_m=road_length_for(20.0, 4.0)),
                        Scenario(speed_kmh=20.0, duration_s=4.0)).run()
        cols = {n: res[n] for n in res.names}
        offline = np.column_stack([derived_columns(cols, names=RIPPLE_INPUTS)[n] for n in RIPPLE_INPUTS])
        d = DerivedInputs(RIPPLE_INPUTS)
        stepped = np.array([[d.update({n: float(v[i]) for n, v in cols.items()}, np.full(4, 0.8))[n]
                             for n in RIPPLE_INPUTS] for i in range(len(res))])
        np.testing.assert_array_equal(stepped, offline)
        spread[road] = offline[150:].std(axis=0).max()  # in time, after the start (the driven wheels slip: an offset)
    assert spread["cleats"] > 1e-3 and spread["cleats"] > 1000 * spread["waves:wavelength_m=15,amplitude_m=0.0001"]


def test_the_wheel_speed_ripple_is_a_ratio_zero_at_a_standstill_and_none_without_a_speed() -> None:
    np.testing.assert_allclose(wheel_speed_ripple(np.array([[10.0, 10.0, 11.0, 9.0]])), [[0.0, 0.0, 0.1, -0.1]])
    np.testing.assert_array_equal(wheel_speed_ripple(np.array([0.5, 0.0, 0.9, 0.2])), np.zeros(4))  # mean < 1 rad/s
    got = DerivedInputs(RIPPLE_INPUTS).update({"wheel_speed_fl": None, "wheel_speed_fr": 10.0, "wheel_speed_rl": 10.0,
                                               "wheel_speed_rr": 10.0}, np.full(4, 0.8))
    assert [got[n] for n in RIPPLE_INPUTS] == [None] * 4
