"""The ONNX virtual sensor: signals already on the bus in, four unsprung velocities out.

The ECU runs models with onnxruntime only (no torch, never an unpickled file).
Any ONNX model that meets the contract of :mod:`ecu.contract` loads:

- one file whose single input is ``[N, n_features]`` (float32) and whose output is
  ``[N, 4]`` (FL, FR, RL, RR), or
- a folder with four per-corner files ``*fl.onnx``, ``*fr.onnx``, ``*rl.onnx``,
  ``*rr.onnx``, each with output ``[N, 1]`` (the thesis's one network per corner).

The feature order is the model's metadata entry ``input_names`` (a JSON list)
when present, else the default order of :data:`ecu.contract.VIRTUAL_SENSOR_INPUTS`.
A temporal model declares ``window`` = W in its metadata: its input is the last W
feature vectors, oldest first ([N, W * n_features]); the sensor keeps that history
itself and reports the estimate invalid until it is full.
A recurrent model carries its state across ECU cycles through the graph: a second input
``state_in`` [1, H] and a second output ``state_out`` [1, H]; the sensor feeds each cycle's
``state_out`` back as the next cycle's ``state_in`` (zeros after a reset).
Loading checks all of this and fails with one line naming the file; at run
time a NaN input or a non-finite output is reported as an invalid estimate,
never an exception.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dbc.vocabulary import CORNERS
from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.errors import ModelError

#: Where the shipped models live, one folder each (``ecu/models/<name>/``).
MODELS_DIR = Path(__file__).resolve().parent / "models"
#: The model ``ecu run`` (and every bench and comfort command) loads by default.
SHIPPED_MODEL = MODELS_DIR / "hybrid-preview"
#: The thesis's network per corner (Table 2.3), trained on the thesis roads: the reproduction's model
#: (Table 2.4, the chapter 4 tables), shipped beside the default.
THESIS_MODEL = MODELS_DIR / "thesis-mlp"



@dataclass(frozen=True)
class Estimate:
    """One cycle's output: velocities [m/s] and per-corner validity."""

    zu_dot: np.ndarray
    valid: np.ndarray


def _options():
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1  # one ECU cycle is tiny: threads only add latency and jitter
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    return opts


def _session(path: Path):  # -> onnxruntime.InferenceSession
    import onnxruntime as ort

    if not path.is_file():
        raise ModelError(f"{path}: model file not found")
    try:
        return ort.InferenceSession(str(path), sess_options=_options(), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for every load failure
        reason = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{path}: not a loadable ONNX model ({reason})") from None


def _window(session, path: Path) -> int:
    raw = session.get_modelmeta().custom_metadata_map.get("window", "1")
    try:
        w = int(raw)
    except ValueError:
        raise ModelError(f"{path}: metadata 'window' must be a whole number, got {raw!r}") from None
    if not 1 <= w <= 1000:
        raise ModelError(f"{path}: metadata 'window' must be within 1..1000, got {w}")
    return w


def _input_names(session, path: Path) -> tuple[str, ...]:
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


def _merged_session(files: list[Path]):
    """One session running the four per-corner graphs side by side, outputs concatenated [N, 4].

    One onnxruntime call per ECU cycle instead of four: the per-call overhead dominates these small
    networks. The graphs are the same nodes with prefixed names, so the numbers are identical.
    None if the models cannot be merged (then the four sessions are used as they are).
    """
    try:
        import onnx
        import onnxruntime as ort
        from onnx import compose, helper

        models = [compose.add_prefix(onnx.load(str(f)), f"c{i}_") for i, f in enumerate(files)]
        input_info = onnx.ValueInfoProto()
        input_info.CopyFrom(models[0].graph.input[0])
        input_info.name = "features"
        nodes, inits, outs = [], [], []
        for m in models:
            g = m.graph
            nodes.append(helper.make_node("Identity", ["features"], [g.input[0].name]))
            nodes.extend(g.node)
            inits.extend(g.initializer)
            outs.append(g.output[0].name)
        nodes.append(helper.make_node("Concat", outs, ["zu_dot"], axis=1))
        out_info = helper.make_tensor_value_info("zu_dot", onnx.TensorProto.FLOAT, ["N", 4])
        merged = helper.make_model(helper.make_graph(nodes, "virtual_sensor_4", [input_info], [out_info], inits),
                                   opset_imports=models[0].opset_import)
        merged.ir_version = models[0].ir_version
        return ort.InferenceSession(merged.SerializeToString(), sess_options=_options(),
                                    providers=["CPUExecutionProvider"])
    except Exception:  # any model the merge does not understand still runs, four calls a cycle
        return None


def _state_size(session, path: Path) -> int:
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


class VirtualSensor:
    """Loaded model(s) plus the feature order they expect."""

    def __init__(self, sessions: list, input_names: tuple[str, ...], source: Path, window: int = 1) -> None:
        self._sessions = sessions
        self.input_names = input_names
        self.source = source
        self.window = window
        self._in = [s.get_inputs()[0].name for s in sessions]
        self._buf = np.zeros((1, window * len(input_names)), dtype=np.float32)
        """The model's input: the last ``window`` feature vectors, oldest first (NaN until filled)."""
        self._width = len(input_names)
        self.metadata: dict[str, str] = dict(sessions[0].get_modelmeta().custom_metadata_map)
        """The (first) model file's ONNX metadata: provenance and training domain for the guard."""
        self._state: np.ndarray | None = None  # a recurrent model's state, [1, H] float32
        self._io: tuple | None = None  # (session, its IO binding or None) once bound (_bind)
        self.reset()

    def reset(self) -> None:
        """Forget the history of a temporal model (after a gap in the inputs)."""
        if self.window > 1:
            self._buf[:] = np.nan
        if self._state is not None:
            self._state[:] = 0.0

    @property
    def state_size(self) -> int:
        """H of a recurrent model (0: the model has no state)."""
        return 0 if self._state is None else int(self._state.shape[1])

    def _bind(self) -> None:
        """Bind the one session's input, output (and state) to this sensor's own arrays.

        Why: ``run`` with a feed dictionary converts the input and allocates the outputs on every call;
        a bound run reads ``_buf`` and writes ``_out`` in place, about 9 us less per ECU cycle, same numbers.
        Four per-corner sessions (a folder whose graphs could not be merged) are run as they are.
        """
        session = self._sessions[0]
        if len(self._sessions) != 1:
            self._io = (session, None)
            return
        io = session.io_binding()
        io.bind_cpu_input(self._in[0] if self._state is None else "features", self._buf)
        self._out = np.zeros((1, 4), dtype=np.float32)
        out_name = "zu_dot" if self._state is not None else session.get_outputs()[0].name
        io.bind_output(out_name, "cpu", 0, np.float32, [1, 4], self._out.ctypes.data)
        if self._state is not None:
            self._state_out = np.zeros_like(self._state)
            io.bind_cpu_input("state_in", self._state)
            io.bind_output("state_out", "cpu", 0, np.float32, list(self._state.shape), self._state_out.ctypes.data)
        self._io = (session, io)

    def warm(self) -> None:
        """Run the network once on the present window and throw the result away (no state changes)."""
        if self._io is None or self._io[0] is not self._sessions[0] or self._io[1] is None:
            return
        self._io[0].run_with_iobinding(self._io[1])  # writes only _out and _state_out, both read after a run

    def _run(self) -> np.ndarray:
        if self._io is None or self._io[0] is not self._sessions[0]:  # first run, or the sessions were merged
            self._bind()
        session, io = self._io  # type: ignore[misc]
        if io is not None:
            session.run_with_iobinding(io)
            if self._state is not None:
                self._state[:] = self._state_out
            return self._out.astype(np.float64).ravel()
        return np.concatenate([np.asarray(s.run(None, {n: self._buf})[0], dtype=np.float64).ravel()
                               for s, n in zip(self._sessions, self._in, strict=True)])

    @classmethod
    def load(cls, path: str | Path) -> VirtualSensor:
        path = Path(path)
        onnx_files = sorted(path.glob("*.onnx")) if path.is_dir() else []
        if len(onnx_files) == 1 and not onnx_files[0].name.endswith(f"{CORNERS[0]}.onnx"):
            path = onnx_files[0]  # a model folder: one four-output network beside its card
        if path.is_dir():
            files = []
            for suffix in CORNERS:
                found = sorted(path.glob(f"*{suffix}.onnx"))
                if len(found) != 1:
                    raise ModelError(f"{path}: expected exactly one '*{suffix}.onnx' per corner, found {len(found)}")
                files.append(found[0])
            sessions = [_session(f) for f in files]
            expected_out = 1
        else:
            files = [path]
            sessions = [_session(path)]
            expected_out = 4
        names = _input_names(sessions[0], files[0])
        window = _window(sessions[0], files[0])
        state_size = _state_size(sessions[0], files[0]) if len(files) == 1 else 0
        for f, s in zip(files, sessions, strict=True):
            ins, outs = s.get_inputs(), s.get_outputs()
            if state_size:
                ins, outs = [i for i in ins if i.name == "features"], [o for o in outs if o.name == "zu_dot"]
            if len(ins) != 1:
                raise ModelError(f"{f}: the model must have one input tensor, it has {len(ins)}")
            width = ins[0].shape[-1] if ins[0].shape else None
            if isinstance(width, int) and width != window * len(names):
                raise ModelError(f"{f}: input has {width} features but the contract lists "
                                 f"{window} x {len(names)}")
            if _input_names(s, f) != names or _window(s, f) != window:
                raise ModelError(f"{f}: its input_names or window differ from the other corners' models")
            out_width = outs[0].shape[-1] if outs[0].shape else None
            if isinstance(out_width, int) and out_width != expected_out:
                raise ModelError(f"{f}: output has {out_width} values per sample, expected {expected_out}")
        sensor = cls(sessions, names, path, window)
        if state_size:
            sensor._state = np.zeros((1, state_size), dtype=np.float32)
        sensor._probe(files)
        if len(sessions) == 4:
            merged = _merged_session(files)
            if merged is not None:
                sensor._sessions = [merged]
                sensor._in = ["features"]
        return sensor

    def _probe(self, files: list[Path]) -> None:
        """Run once on zeros: catches models whose shapes only fail at run time."""
        try:
            self._buf[:] = 0.0
            size = int(self._run().size)
            self.reset()
        except Exception as exc:
            raise ModelError(f"{files[0]}: the model fails on a [1, {self._buf.shape[1]}] input "
                             f"({str(exc).strip().splitlines()[0][:160]})") from None
        if size != 4:
            raise ModelError(f"{files[0]}: the model returns {size} values for one sample, expected 4")

    def features(self, signals: Mapping[str, float | None]) -> np.ndarray:
        """The feature vector in model order (NaN where a signal is missing)."""
        return np.array([np.nan if (v := signals.get(n)) is None else float(v) for n in self.input_names])

    def estimate(self, features: np.ndarray) -> Estimate:
        """Four unsprung velocities; invalid (NaN, valid False) if any input or output is not finite."""
        x = np.asarray(features, dtype=np.float64)
        if x.shape != (self._width,) or not np.isfinite(x).all():
            self.reset()
            return Estimate(np.full(4, np.nan), np.zeros(4, dtype=bool))
        buf, k = self._buf[0], self._width
        if self.window > 1:  # the window slides in place: one copy a cycle
            buf[:-k] = buf[k:]
            buf[-k:] = x
            if buf[0] != buf[0]:  # NaN: the window is not full yet
                return Estimate(np.full(4, np.nan), np.zeros(4, dtype=bool))
        else:
            buf[:] = x
        out = self._run()  # a fresh array
        valid = np.isfinite(out)
        return Estimate(out if valid.all() else np.where(valid, out, np.nan), valid)
