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
itself and reports the estimate invalid until it is full. ``cycle_s`` (default 0.01 s) is the
sample period the model was trained at; an ECU running a whole multiple faster feeds the window
every n-th cycle's features (:meth:`VirtualSensor.run_at`).
A recurrent model carries its state across ECU cycles through the graph: a second input
``state_in`` [1, H] and a second output ``state_out`` [1, H]; the sensor feeds each cycle's
``state_out`` back as the next cycle's ``state_in`` (zeros after a reset).
Loading checks all of this and fails with one line naming the file; at run
time a NaN input or a non-finite output is reported as an invalid estimate,
never an exception.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dbc.vocabulary import CORNERS
from ecu.derived_inputs import filter_calibration
from ecu.errors import ModelError
from ecu.model_file import (
    DEFAULT_CYCLE_S,
    merged_session,
    model_cycle_s,
    model_input_names,
    model_state_size,
    model_window,
    open_session,
)

#: Where the shipped models live, one folder each (``ecu/models/<name>/``).
MODELS_DIR = Path(__file__).resolve().parent / "models"
#: The model ``ecu run`` (and every bench and comfort command) loads by default.
SHIPPED_MODEL = MODELS_DIR / "hybrid-ripple"
#: The thesis's network per corner (Table 2.3), trained on the thesis roads: the reproduction's model
#: (Table 2.4, the chapter 4 tables), shipped beside the default.
THESIS_MODEL = MODELS_DIR / "thesis-mlp"



@dataclass(frozen=True)
class Estimate:
    """One cycle's output: velocities [m/s] and per-corner validity."""

    zu_dot: np.ndarray
    valid: np.ndarray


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
        self.cycle_s = DEFAULT_CYCLE_S
        """The sample period [s] of the model's training data (metadata ``cycle_s``)."""
        self._hist: np.ndarray | None = None  # at a faster ECU: every cycle's features, for a dilated window
        self._dilation = 1
        self.reset()

    def reset(self) -> None:
        """Forget the history of a temporal model (after a gap in the inputs)."""
        if self.window > 1:
            self._buf[:] = np.nan
        if self._hist is not None:
            self._hist[:] = np.nan
        if self._state is not None:
            self._state[:] = 0.0

    def run_at(self, ecu_cycle_s: float) -> None:
        """Feed the model at an ECU cycle faster than its own, keeping its time base.

        Why: a window of 10 samples trained 10 ms apart means 100 ms of history; fed every 2 ms cycle it
        would see 20 ms, and the shipped sensor then held an untuned law at its lowest current. So at an
        ECU cycle ``cycle_s / n`` the window is built from every n-th cycle's features (the newest always
        included), and the estimate is still fresh every cycle. A recurrent model's state steps once per
        call, so it runs only at its own rate; any other ratio than a whole number is refused too.
        """
        ratio = self.cycle_s / ecu_cycle_s
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-6 * n:
            raise ModelError(f"{self.source}: trained at {1 / self.cycle_s:g} Hz, the ECU runs at "
                             f"{1 / ecu_cycle_s:g} Hz; use a rate that is a whole multiple of the model's")
        if n > 1 and self._state is not None:
            raise ModelError(f"{self.source}: a recurrent model runs at its own rate only ({1 / self.cycle_s:g} Hz), "
                             f"not at {1 / ecu_cycle_s:g} Hz")
        self._hist = (np.full(((self.window - 1) * n + 1, self._width), np.nan, dtype=np.float32)
                      if n > 1 and self.window > 1 else None)
        self._dilation = n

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
            sessions = [open_session(f) for f in files]
            expected_out = 1
        else:
            files = [path]
            sessions = [open_session(path)]
            expected_out = 4
        names = model_input_names(sessions[0], files[0])
        window = model_window(sessions[0], files[0])
        state_size = model_state_size(sessions[0], files[0]) if len(files) == 1 else 0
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
            if model_input_names(s, f) != names or model_window(s, f) != window:
                raise ModelError(f"{f}: its input_names or window differ from the other corners' models")
            out_width = outs[0].shape[-1] if outs[0].shape else None
            if isinstance(out_width, int) and out_width != expected_out:
                raise ModelError(f"{f}: output has {out_width} values per sample, expected {expected_out}")
        sensor = cls(sessions, names, path, window)
        sensor.cycle_s = model_cycle_s(sessions[0], files[0])
        filter_calibration(sensor.metadata, files[0])  # a malformed entry fails at load, with the file's name
        if state_size:
            sensor._state = np.zeros((1, state_size), dtype=np.float32)
        sensor._probe(files)
        if len(sessions) == 4:
            merged = merged_session(files)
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
        if self._hist is not None:  # an ECU faster than the model: every n-th cycle's features, newest last
            h = self._hist
            h[:-1] = h[1:]
            h[-1] = x
            if h[0, 0] != h[0, 0]:
                return Estimate(np.full(4, np.nan), np.zeros(4, dtype=bool))
            buf.reshape(self.window, k)[:] = h[::self._dilation]
        elif self.window > 1:  # the window slides in place: one copy a cycle
            buf[:-k] = buf[k:]
            buf[-k:] = x
            if buf[0] != buf[0]:  # NaN: the window is not full yet
                return Estimate(np.full(4, np.nan), np.zeros(4, dtype=bool))
        else:
            buf[:] = x
        out = self._run()  # a fresh array
        valid = np.isfinite(out)
        return Estimate(out if valid.all() else np.where(valid, out, np.nan), valid)
