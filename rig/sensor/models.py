"""Past the thesis: a four-output network, a temporal network, and both splits for every model.

- ``mlp4``: the thesis network with four outputs (one network for the car).
- ``tdnn4``: a time-delay network: the same layers over the last ``window`` samples of
  the 12 inputs (a 1-D convolution over time with one full-width kernel), four outputs.
  At 100 Hz a 10-sample window is the last 100 ms: enough to see a wheel-hop period
  (12 Hz) and the body's response to it, which a single sample cannot.

Windows never cross scenarios and are taken in time order; the split label of a
window is that of its last sample, so the random split keeps the thesis's
protocol and the split by scenario stays leak-free.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from dbc.vocabulary import CORNERS
from ecu.contract import VIRTUAL_SENSOR_INPUTS, VIRTUAL_SENSOR_TARGETS
from rig.sensor.export import mlp_to_onnx, save_onnx
from rig.sensor.lazy_windows import LazyWindows, window_ends
from rig.sensor.metrics import mae, r2, rmse
from rig.sensor.studies import StudyRow
from rig.sensor.train import MlpWeights, TrainConfig, train_mlp


@dataclass(frozen=True)
class ModelSpec:
    name: str
    window: int = 1
    hidden: tuple[int, ...] = (256, 128)
    inputs: tuple[str, ...] = VIRTUAL_SENSOR_INPUTS


MODELS = {"mlp4": ModelSpec("mlp4"), "tdnn4": ModelSpec("tdnn4", window=10)}


def windowed(data: dict[str, np.ndarray], inputs: Sequence[str], window: int,
             dtype: type = np.float64, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Rows [x(t-W+1) .. x(t)] flattened (oldest first), and the index of each window's last sample.

    ``dtype=np.float32`` halves the memory of a large corpus (the network trains in float32 anyway).
    ``stride`` keeps every stride-th window of each scenario (the first one always). A window never
    spans two scenarios (rig/sensor/lazy_windows.py: the corpus trains on the same rows gathered per batch).
    """
    x = np.column_stack([data[n] for n in inputs]).astype(dtype, copy=False)
    ends = window_ends(data["scenario"], window, stride)
    return LazyWindows(x, ends, window).materialise(), ends


def _targets(data: dict[str, np.ndarray], ends: np.ndarray) -> np.ndarray:
    return np.column_stack([data[t][ends] for t in VIRTUAL_SENSOR_TARGETS])


def _rows(label: str, spec: ModelSpec, y_val, p_val, y_test, p_test) -> list[StudyRow]:
    return [StudyRow(label, spec.name, c, rmse(y_val[:, i], p_val[:, i]), rmse(y_test[:, i], p_test[:, i]),
                     r2(y_test[:, i], p_test[:, i]), mae(y_test[:, i], p_test[:, i])) for i, c in enumerate(CORNERS)]


def train_random_split(data: dict[str, np.ndarray], spec: ModelSpec,
                       cfg: TrainConfig | None = None) -> tuple[MlpWeights, list[StudyRow]]:
    cfg = replace(cfg or TrainConfig(), hidden=spec.hidden)
    x, ends = windowed(data, spec.inputs, spec.window)
    y = _targets(data, ends)
    split = data["split"][ends]
    m = {s: split == s for s in ("train", "val", "test")}
    w = train_mlp(x[m["train"]], y[m["train"]], x[m["val"]], y[m["val"]], cfg)
    return w, _rows("random split", spec, y[m["val"]], w.predict(x[m["val"]]), y[m["test"]], w.predict(x[m["test"]]))


def train_by_scenario(data: dict[str, np.ndarray], spec: ModelSpec, cfg: TrainConfig | None = None,
                      progress: Callable[[str], None] | None = None) -> list[StudyRow]:
    """Each scenario left out in turn; validation is 20 % of the remaining rows, at random."""
    cfg = replace(cfg or TrainConfig(), hidden=spec.hidden)
    x, ends = windowed(data, spec.inputs, spec.window)
    y = _targets(data, ends)
    scen = data["scenario"][ends]
    rng = np.random.default_rng(cfg.seed)
    rows: list[StudyRow] = []
    for sid in np.unique(scen):
        test = scen == sid
        others = np.flatnonzero(~test)
        val = np.zeros_like(test)
        val[rng.choice(others, size=len(others) // 5, replace=False)] = True
        train = ~test & ~val
        w = train_mlp(x[train], y[train], x[val], y[val], cfg)
        rows += _rows(f"scenario {int(sid)}", spec, y[val], w.predict(x[val]), y[test], w.predict(x[test]))
        if progress:
            progress(f"{spec.name} scenario {int(sid)}")
    return rows


def export(w: MlpWeights, spec: ModelSpec, out: Path, metadata: dict) -> Path:
    """One ONNX file with four outputs; a temporal model carries ``window`` for the ECU."""
    meta = {**metadata, "window": str(spec.window), "model": spec.name}
    return save_onnx(mlp_to_onnx(w, spec.inputs, list(VIRTUAL_SENSOR_TARGETS), meta), out / f"{spec.name}.onnx")


def write_card(out: Path, spec: ModelSpec, rows: Sequence[StudyRow], dataset_hash: str) -> Path:
    """MODEL_CARD.md beside the exported file: what it is, its inputs, both splits' metrics."""
    rnd = [r for r in rows if r.variant == spec.name and r.table == "random split"]
    scn = [r for r in rows if r.variant == spec.name and r.table.startswith("scenario")]
    lines = [f"# Virtual sensor `{spec.name}`", "",
             f"One network, four outputs (zu_dot FL, FR, RL, RR [m/s]); hidden layers {list(spec.hidden)}, ReLU; "
             f"input: the last {spec.window} sample(s) at 100 Hz of {', '.join(spec.inputs)} "
             "(z-score inside the graph; metadata `window` tells the ECU).",
             "", f"Trained on the random split of the thesis dataset (content hash `{dataset_hash}`).", "",
             "| corner | random split test RMSE [m/s] | R^2 | split by scenario mean test RMSE [m/s] | mean R^2 |",
             "|---|---|---|---|---|"]
    for c in CORNERS:
        r = next(x for x in rnd if x.corner == c)
        s = [x for x in scn if x.corner == c]
        lines.append(f"| {c.upper()} | {r.test_rmse:.4f} | {r.r2:.3f} | {np.mean([x.test_rmse for x in s]):.4f} | "
                     f"{np.mean([x.r2 for x in s]):.3f} |")
    path = out / "MODEL_CARD.md"
    path.write_text("\n".join(lines) + "\n")
    return path
