"""A virtual-sensor model file as onnxruntime sees it: its session and what its metadata declare.

Kept apart from :mod:`ecu.virtual_sensor` (which runs a loaded model each cycle) because loading is
where every malformed file must fail, with one line naming the file, before the ECU starts.
"""

from __future__ import annotations

import json
from pathlib import Path

from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.errors import ModelError

DEFAULT_CYCLE_S = 0.01
"""The cycle a model without a ``cycle_s`` entry was trained at: 100 Hz, the contract's rate (every
dataset and corpus of this project is sampled at it)."""


def session_options():
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1  # one ECU cycle is tiny: threads only add latency and jitter
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    return opts


def open_session(path: Path):  # -> onnxruntime.InferenceSession
    import onnxruntime as ort

    if not path.is_file():
        raise ModelError(f"{path}: model file not found")
    try:
        return ort.InferenceSession(str(path), sess_options=session_options(), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for every load failure
        reason = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{path}: not a loadable ONNX model ({reason})") from None


def model_window(session, path: Path) -> int:
    raw = session.get_modelmeta().custom_metadata_map.get("window", "1")
    try:
        w = int(raw)
    except ValueError:
        raise ModelError(f"{path}: metadata 'window' must be a whole number, got {raw!r}") from None
    if not 1 <= w <= 1000:
        raise ModelError(f"{path}: metadata 'window' must be within 1..1000, got {w}")
    return w


def model_input_names(session, path: Path) -> tuple[str, ...]:
    meta = session.get_modelmeta().custom_metadata_map
    if "input_names" not in meta:
        return VIRTUAL_SENSOR_INPUTS
    try:
        names = tuple(json.loads(meta["input_names"]))
    except (ValueError, TypeError):
        raise ModelError(f"{path}: metadata 'input_names' is not a JSON list of signal names") from None
    if not names or not all(isinstance(n, str) for n in names):
        raise ModelError(f"{path}: metadata 'input_names' must list the input signals")
    return names


def merged_session(files: list[Path]):
    """One session running the four per-corner graphs side by side, outputs concatenated [N, 4].

    One onnxruntime call per ECU cycle instead of four: the per-call overhead dominates these small
    networks. The graphs are the same nodes with prefixed names, so the numbers are identical.
    None if the models cannot be merged (then the four sessions are used as they are).
    """
    try:
        import onnx
        import onnxruntime as ort
        from onnx import helper

        models = [onnx.load(str(f)) for f in files]
        out_info = helper.make_tensor_value_info("zu_dot", onnx.TensorProto.FLOAT, ["N", 4])
        merged = helper.make_model(side_by_side(models, "c", "Concat", "virtual_sensor_4", out_info, axis=1),
                                   opset_imports=models[0].opset_import)
        merged.ir_version = models[0].ir_version
        return ort.InferenceSession(merged.SerializeToString(), sess_options=session_options(),
                                    providers=["CPUExecutionProvider"])
    except Exception:  # any model the merge does not understand still runs, four calls a cycle
        return None


def side_by_side(models: list, prefix: str, combine: str, name: str, output, **attrs):  # -> onnx.GraphProto
    """One graph that feeds its input ``features`` to every model (names prefixed ``{prefix}{i}_``) and joins
    their outputs with one ``combine`` node (``Concat`` of four corners, ``Mean`` of an ensemble) into
    ``zu_dot``, described by the ValueInfo ``output``."""
    import onnx
    from onnx import compose, helper

    nodes, inits, outs = [], [], []
    for i, m in enumerate(models):
        g = compose.add_prefix(m, f"{prefix}{i}_").graph
        nodes.append(helper.make_node("Identity", ["features"], [g.input[0].name]))
        nodes.extend(g.node)
        inits.extend(g.initializer)
        outs.append(g.output[0].name)
    nodes.append(helper.make_node(combine, outs, ["zu_dot"], **attrs))
    input_info = onnx.ValueInfoProto()
    input_info.CopyFrom(models[0].graph.input[0])
    input_info.name = "features"
    return helper.make_graph(nodes, name, [input_info], [output], inits)


def model_state_size(session, path: Path) -> int:
    """H if the model is recurrent (inputs features + state_in, outputs zu_dot + state_out), else 0."""
    ins = {i.name: i for i in session.get_inputs()}
    if "state_in" not in ins:
        return 0
    outs = {o.name for o in session.get_outputs()}
    if set(ins) != {"features", "state_in"} or not {"zu_dot", "state_out"} <= outs:
        raise ModelError(f"{path}: a recurrent model needs inputs 'features' and 'state_in' and outputs 'zu_dot' "
                         f"and 'state_out'; it has inputs {sorted(ins)} and outputs {sorted(outs)}")
    h = ins["state_in"].shape[-1] if ins["state_in"].shape else None
    if not isinstance(h, int) or h <= 0:
        raise ModelError(f"{path}: 'state_in' must have a fixed size [1, H], it has shape {ins['state_in'].shape}")
    return h


def model_cycle_s(session, path: Path) -> float:
    """The sample period [s] the model's window and state were trained at (metadata ``cycle_s``)."""
    raw = session.get_modelmeta().custom_metadata_map.get("cycle_s", str(DEFAULT_CYCLE_S))
    try:
        cycle = float(raw)
    except ValueError:
        raise ModelError(f"{path}: metadata 'cycle_s' must be a number of seconds, got {raw!r}") from None
    if not 1e-4 <= cycle <= 1.0:
        raise ModelError(f"{path}: metadata 'cycle_s' must be within 0.0001..1 s, got {cycle}")
    return cycle
