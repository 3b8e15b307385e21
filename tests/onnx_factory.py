"""Small ONNX models for tests, built with onnx.helper (no torch needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from ecu.contract import VIRTUAL_SENSOR_INPUTS


def linear_model(path: Path, weights: np.ndarray, bias: np.ndarray, input_names=VIRTUAL_SENSOR_INPUTS,
                 n_in: int | None = None, write_names: bool = True) -> Path:
    """y = x W + b with x [N, n_in] float32 and y [N, W.shape[1]]."""
    n_in = n_in or weights.shape[0]
    n_out = weights.shape[1]
    w = numpy_helper.from_array(weights.astype(np.float32), "W")
    b = numpy_helper.from_array(bias.astype(np.float32), "B")
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["features", "W"], ["xw"]), helper.make_node("Add", ["xw", "B"], ["zu_dot"])],
        "linear_vs",
        [helper.make_tensor_value_info("features", TensorProto.FLOAT, ["N", n_in])],
        [helper.make_tensor_value_info("zu_dot", TensorProto.FLOAT, ["N", n_out])],
        initializer=[w, b],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    if write_names:
        helper.set_model_props(model, {"input_names": json.dumps(list(input_names))})
    onnx.checker.check_model(model)
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save(model, path)
    return path


def wheel_speed_model(path: Path) -> Path:
    """A crude sensor: zu_dot_i ~ gain * (wheel speed_i - mean of wheel speeds) plus a pitch-rate term."""
    w = np.zeros((12, 4))
    idx = {n: i for i, n in enumerate(VIRTUAL_SENSOR_INPUTS)}
    for k, c in enumerate(("fl", "fr", "rl", "rr")):
        w[idx[f"wheel_speed_{c}"], k] = 0.3
        for other in ("fl", "fr", "rl", "rr"):
            w[idx[f"wheel_speed_{other}"], k] -= 0.3 / 4
        w[idx["pitch_rate"], k] = 0.5 if k < 2 else -0.5
    return linear_model(path, w, np.zeros(4))
