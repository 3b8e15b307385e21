"""A trained fully connected network as one self-contained ONNX file.

The graph holds everything the ECU needs: the z-score normalisation (Sub, Div),
the layers (MatMul, Add, Relu) and metadata (input names in order, their units,
the outputs, the dataset's content hash, the metrics, the architecture). It is
written with onnx.helper from the weights, node by node, so the file is exactly
the network that was evaluated, and checked with onnx.checker.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from common.atomic_io import atomic_path
from ecu.contract import input_units
from ecu.model_file import DEFAULT_CYCLE_S
from rig.sensor.train import MlpWeights

OPSET = 17


def mlp_to_onnx(weights: MlpWeights, input_names: Sequence[str], output_names: Sequence[str],
                metadata: Mapping[str, object] | None = None,
                residual_of: Sequence[int] | None = None) -> onnx.ModelProto:
    """Build the ONNX model of ``weights`` (float32 inside, [N, n_in] -> [N, n_out]).

    ``residual_of``: the network learnt a correction; the output is the network's plus these raw
    input columns (one per output, for example a physics estimate the network corrects).
    """
    n_in = int(weights.mean.size)  # a temporal model's input is several samples of ``input_names``
    inits = [numpy_helper.from_array(weights.mean.astype(np.float32).reshape(1, n_in), "mean"),
             numpy_helper.from_array(weights.std.astype(np.float32).reshape(1, n_in), "std")]
    nodes = [helper.make_node("Sub", ["features", "mean"], ["centred"]),
             helper.make_node("Div", ["centred", "std"], ["h0"])]
    h = "h0"
    for i, (w, b) in enumerate(weights.layers):
        inits += [numpy_helper.from_array(w.astype(np.float32), f"W{i}"),
                  numpy_helper.from_array(b.astype(np.float32), f"B{i}")]
        last = i == len(weights.layers) - 1
        head = ("correction" if residual_of is not None else "zu_dot") if last else f"a{i}"
        nodes += [helper.make_node("MatMul", [h, f"W{i}"], [f"mm{i}"]),
                  helper.make_node("Add", [f"mm{i}", f"B{i}"], [head])]
        if not last:
            nodes.append(helper.make_node("Relu", [f"a{i}"], [f"h{i + 1}"]))
            h = f"h{i + 1}"
    n_out = weights.layers[-1][0].shape[1]
    if residual_of is not None:
        if len(residual_of) != n_out:
            raise ValueError(f"residual_of names {len(residual_of)} columns for {n_out} outputs")
        inits.append(numpy_helper.from_array(np.asarray(residual_of, dtype=np.int64), "residual_idx"))
        nodes += [helper.make_node("Gather", ["features", "residual_idx"], ["baseline"], axis=1),
                  helper.make_node("Add", ["correction", "baseline"], ["zu_dot"])]
    graph = helper.make_graph(nodes, "virtual_sensor",
                              [helper.make_tensor_value_info("features", TensorProto.FLOAT, ["N", n_in])],
                              [helper.make_tensor_value_info("zu_dot", TensorProto.FLOAT, ["N", n_out])],
                              initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="suspension-vecu")
    model.ir_version = 8
    props = {
        "input_names": json.dumps(list(input_names)),
        "input_units": json.dumps(list(input_units(input_names).values())),
        "output_names": json.dumps(list(output_names)),
        "architecture": json.dumps([n_in, *[w.shape[1] for w, _ in weights.layers]]),
        "cycle_s": f"{DEFAULT_CYCLE_S:g}",  # every dataset and corpus is sampled at 100 Hz; a caller may say otherwise
        **{k: v if isinstance(v, str) else json.dumps(v) for k, v in (metadata or {}).items()},
    }
    helper.set_model_props(model, props)
    onnx.checker.check_model(model)
    return model


def save_onnx(model: onnx.ModelProto, path: str | Path) -> Path:
    dest = Path(path)
    with atomic_path(dest) as tmp:
        onnx.save(model, tmp)
    return dest
