"""The ECU's ONNX virtual sensor: loading, contract checks, run-time validity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.errors import ModelError
from ecu.virtual_sensor import VirtualSensor
from tests.onnx_factory import linear_model

RNG = np.random.default_rng(1)


def test_single_file_model_matches_its_equation(tmp_path: Path) -> None:
    w, b = RNG.normal(size=(12, 4)), RNG.normal(size=4)
    vs = VirtualSensor.load(linear_model(tmp_path / "vs.onnx", w, b))
    assert vs.input_names == VIRTUAL_SENSOR_INPUTS
    x = RNG.normal(size=12)
    est = vs.estimate(x)
    np.testing.assert_allclose(est.zu_dot, x @ w + b, rtol=1e-5, atol=1e-5)
    assert est.valid.all()


def test_per_corner_folder_and_custom_input_order(tmp_path: Path) -> None:
    names = tuple(reversed(VIRTUAL_SENSOR_INPUTS))[:11]
    ws = []
    for c in ("fl", "fr", "rl", "rr"):
        w = RNG.normal(size=(11, 1))
        ws.append(w)
        linear_model(tmp_path / "models" / f"thesis_{c}.onnx", w, np.zeros(1), input_names=names)
    vs = VirtualSensor.load(tmp_path / "models")
    assert vs.input_names == names
    signals = {n: float(i) for i, n in enumerate(VIRTUAL_SENSOR_INPUTS)}
    x = vs.features(signals)
    np.testing.assert_allclose(x, [signals[n] for n in names])
    np.testing.assert_allclose(vs.estimate(x).zu_dot, [float(x @ w[:, 0]) for w in ws], rtol=1e-5)


def test_nan_or_missing_input_gives_invalid_estimate_not_an_exception(tmp_path: Path) -> None:
    vs = VirtualSensor.load(linear_model(tmp_path / "vs.onnx", np.ones((12, 4)), np.zeros(4)))
    x = np.ones(12)
    x[3] = np.nan
    est = vs.estimate(x)
    assert not est.valid.any() and np.isnan(est.zu_dot).all()
    assert not vs.estimate(vs.features({"accel_z": 1.0})).valid.any()
    assert not vs.estimate(np.ones(5)).valid.any()


def test_model_file_errors_are_one_line_and_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match=r"missing\.onnx: model file not found"):
        VirtualSensor.load(tmp_path / "missing.onnx")
    bad = tmp_path / "garbage.onnx"
    bad.write_bytes(b"this is not a protobuf")
    with pytest.raises(ModelError, match=r"garbage\.onnx: not a loadable ONNX model") as err:
        VirtualSensor.load(bad)
    assert "\n" not in str(err.value)
    wrong_in = linear_model(tmp_path / "wide.onnx", np.ones((13, 4)), np.zeros(4), write_names=False)
    with pytest.raises(ModelError, match="13 features but the contract lists 1 x 12"):
        VirtualSensor.load(wrong_in)
    wrong_out = linear_model(tmp_path / "three.onnx", np.ones((12, 3)), np.zeros(3))
    with pytest.raises(ModelError, match="expected 4"):
        VirtualSensor.load(wrong_out)
    (tmp_path / "incomplete").mkdir()
    linear_model(tmp_path / "incomplete" / "m_fl.onnx", np.ones((12, 1)), np.zeros(1))
    with pytest.raises(ModelError, match=r"fr\.onnx"):
        VirtualSensor.load(tmp_path / "incomplete")
