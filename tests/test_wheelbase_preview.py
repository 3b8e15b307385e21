"""The wheelbase preview: the sensor's own front estimates one wheelbase ago, the same in the ECU as offline."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ecu.calibration import EcuCalibration
from ecu.derived_inputs import COMMAND_INPUTS, KF_INPUTS, DerivedInputs
from ecu.wheelbase_preview import PREVIEW_INPUTS, WheelbasePreview, preview_columns, wheelbase_m
from tests.ecu_loop import ecu_against_offline, tiny_residual_model


def test_the_preview_reads_the_front_wheels_one_wheelbase_back() -> None:
    cal = EcuCalibration()
    assert wheelbase_m(cal) == pytest.approx(2.662)
    p = WheelbasePreview(cal)
    for k in range(100):
        p.record(float(k), -float(k))
    # 10 m/s: 2.662 m take 0.2662 s = 27 cycles (rounded); the last recorded row is 99
    assert p.delay_cycles(10.0) == 27
    assert p.value(10.0) == (100.0 - 27, -(100.0 - 27))
    assert p.value(100.0) == (97.0, -97.0)  # 2.7 cycles -> 3
    assert p.value(2.6) == (0.0, 0.0)  # 102 cycles back: before the first record


def test_too_slow_unknown_or_forgotten_gives_zero() -> None:
    p = WheelbasePreview()
    for k in range(400):
        p.record(1.0 + k, 2.0)
    assert p.value(0.5) == (0.0, 0.0) and p.value(None) == (0.0, 0.0) and p.value(float("nan")) == (0.0, 0.0)
    assert p.value(1.0) == (1.0 + 400 - 266, 2.0)  # the slowest speed it serves still fits the ring buffer
    p.reset()
    assert p.value(10.0) == (0.0, 0.0)


def test_preview_columns_equal_the_ring_buffer() -> None:
    rng = np.random.default_rng(0)
    front = rng.normal(size=(500, 2))
    speed = np.concatenate([np.full(200, 5.0), np.linspace(5.0, 30.0, 300)])
    got = preview_columns(front, speed)
    for k in (100, 250, 499):
        d = round(wheelbase_m(EcuCalibration()) / speed[k] / 0.01)
        np.testing.assert_array_equal(got[k], front[k - d])
    np.testing.assert_array_equal(got[:53], 0.0)  # 2.662 m at 5 m/s: 53 cycles before the first value


def test_preview_columns_equal_the_ring_buffer_on_every_cycle() -> None:
    """Every cycle, including standstill, too slow, NaN and rounding halves, as the ECU's buffer reads it."""
    rng = np.random.default_rng(1)
    front = rng.normal(size=(2000, 2))
    span = wheelbase_m(EcuCalibration()) / 0.01
    speed = np.concatenate([np.zeros(50), np.linspace(0.5, 40.0, 1500), [np.nan, 1.0, span / 10.5, span / 11.5],
                            rng.uniform(0.0, 40.0, 446)])
    p, stepped = WheelbasePreview(), []
    for v, (fl, fr) in zip(speed, front, strict=True):
        stepped.append(p.value(float(v)))
        p.record(float(fl), float(fr))
    np.testing.assert_array_equal(preview_columns(front, speed), np.array(stepped))


def test_the_training_preview_is_the_truth_plus_coloured_noise() -> None:
    from rig.sensor.corpus_data import TEACHER_NOISE_MPS, teacher_preview

    n = 20000
    t = np.arange(n) * 0.01
    cols = {"zu_dot_fl": np.sin(t), "zu_dot_fr": np.cos(t), "vehicle_speed_wheels": np.full(n, 10.0)}
    a, b = teacher_preview(cols, 5, EcuCalibration()), teacher_preview(cols, 5, EcuCalibration())
    np.testing.assert_array_equal(a[PREVIEW_INPUTS[0]], b[PREVIEW_INPUTS[0]])  # seeded per scenario
    err = a[PREVIEW_INPUTS[0]][27:] - np.sin(t[:-27])
    assert abs(np.std(err) - TEACHER_NOISE_MPS) < 0.02
    assert np.corrcoef(err[1:], err[:-1])[0, 1] > 0.8  # coloured, like a sensor's error, not white
    other = teacher_preview(cols, 6, EcuCalibration())
    assert not np.array_equal(other[PREVIEW_INPUTS[0]], a[PREVIEW_INPUTS[0]])


def test_a_preview_model_sees_in_the_ecu_what_it_sees_offline(tmp_path: Path) -> None:
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.evaluate import with_derived_inputs

    inputs = ("accel_z", "roll_rate", "pitch_rate", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl",
              "wheel_speed_rr", *COMMAND_INPUTS, *KF_INPUTS, *PREVIEW_INPUTS)
    path = tiny_residual_model(tmp_path / "preview.onnx", inputs, seed=4, boost=PREVIEW_INPUTS)
    ecu, offline, cols, _, core = ecu_against_offline(path)
    assert not set(core.required_signals) & set(PREVIEW_INPUTS)  # derived, not waited for on the bus
    ok = np.isfinite(offline).all(axis=1)
    assert ok.sum() == 299
    np.testing.assert_allclose(ecu[ok], offline[ok], rtol=0, atol=1e-5)  # float32 inside the graph
    # the preview really fed the model: with it held at zero the estimates after one wheelbase differ
    sensor = VirtualSensor.load(path)
    full = with_derived_inputs(sensor, cols)
    x = np.column_stack([np.zeros(300) if k in PREVIEW_INPUTS else full[k] for k in sensor.input_names])
    blind = np.array([sensor.estimate(row).zu_dot for row in x])
    delay = round(wheelbase_m(core.cal) / (20.0 / 3.6) / 0.01)
    assert np.abs(blind[delay + 5:] - offline[delay + 5:]).max() > 1e-3
    np.testing.assert_allclose(blind[2:delay - 1], offline[2:delay - 1], atol=1e-6)


def test_the_preview_falls_back_to_the_filter_where_the_sensor_has_no_estimate() -> None:
    d = DerivedInputs((*KF_INPUTS, *PREVIEW_INPUTS))
    sig = {"accel_z": 0.5, "roll_rate": 0.01, "pitch_rate": -0.02,
           **{f"wheel_speed_{c}": 100.0 / 0.36 for c in ("fl", "fr", "rl", "rr")}}
    first = d.update(sig, np.full(4, 0.8))
    assert (first["preview_zu_dot_rl"], first["preview_zu_dot_rr"]) == (0.0, 0.0)
    d.record(np.full(4, np.nan))  # no estimate yet (a temporal model's first cycles)
    for _ in range(3):
        got = d.update(sig, np.full(4, 0.8))
        d.record(np.array([0.25, -0.5, 0.0, 0.0]))
    # 100 m/s: 3 cycles back is the first cycle, whose value is the filter's front estimates
    assert got["preview_zu_dot_rl"] == pytest.approx(first["kf_zu_dot_fl"])
    assert got["preview_zu_dot_rr"] == pytest.approx(first["kf_zu_dot_fr"])
    d.reset()
    assert d.update(sig, np.full(4, 0.8))["preview_zu_dot_rl"] == 0.0


def test_the_scaled_training_preview_errs_as_the_fed_back_estimate_does_and_fixed_is_unchanged() -> None:
    """``--preview-noise scaled``: the noise follows the wheel's motion (the estimate's fitted error), so a smooth
    road's preview is not drowned in the rough roads' 0.08 m/s; ``fixed`` draws exactly what it always drew."""
    from rig.sensor.corpus_data import (
        SCALED_NOISE_FLOOR_MPS,
        SCALED_NOISE_GAIN,
        TEACHER_NOISE_MPS,
        preview_noise_mps,
        teacher_preview,
    )

    n = 40000
    t = np.arange(n) * 0.01
    lag = 27  # a wheelbase at 10 m/s, in cycles
    for amplitude in (0.02, 0.5):
        cols = {"time": t, "zu_dot_fl": amplitude * np.sin(t), "zu_dot_fr": amplitude * np.cos(t),
                "vehicle_speed_wheels": np.full(n, 10.0)}
        want = np.hypot(SCALED_NOISE_GAIN * amplitude / np.sqrt(2), SCALED_NOISE_FLOOR_MPS)
        np.testing.assert_allclose(preview_noise_mps(np.column_stack([cols["zu_dot_fl"], cols["zu_dot_fr"]]), t,
                                                     "scaled"), want, rtol=1e-3)
        scaled = teacher_preview(cols, 5, EcuCalibration(), "scaled")
        err = scaled[PREVIEW_INPUTS[0]][lag:] - cols["zu_dot_fl"][:-lag]
        assert abs(np.std(err) / want - 1) < 0.15
        fixed = teacher_preview(cols, 5, EcuCalibration(), "fixed")
        err = fixed[PREVIEW_INPUTS[0]][lag:] - cols["zu_dot_fl"][:-lag]
        assert abs(np.std(err) / TEACHER_NOISE_MPS - 1) < 0.15
    np.testing.assert_array_equal(teacher_preview(cols, 5, EcuCalibration())[PREVIEW_INPUTS[1]],
                                  fixed[PREVIEW_INPUTS[1]])  # the default is fixed
    with pytest.raises(ValueError, match="unknown preview noise 'loud'"):
        preview_noise_mps(np.zeros((3, 2)), np.zeros(3), "loud")
