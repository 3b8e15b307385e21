"""Train, export and evaluate the thesis's virtual sensor: one network per corner.

``train_corner_models`` trains the four networks of Table 2.3 on a dataset's
random split (the thesis's protocol), exports each to a self-contained ONNX
file with its normalisation and metadata, checks that onnxruntime reproduces
torch on the test set, and writes a model card. ``evaluate_models`` scores any
model folder the ECU can load on a dataset or on a freshly simulated road.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from dbc.vocabulary import CORNERS
from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.virtual_sensor import VirtualSensor
from rig.sensor.export import mlp_to_onnx, save_onnx
from rig.sensor.metrics import (
    CornerMetrics,
    corner_metrics,
    plot_time_series,
    table_2_4_markdown,
    write_metrics_csv,
)
from rig.sensor.provenance import metadata_entries
from rig.sensor.train import TrainConfig, torch_predict, train_mlp

ORT_TOLERANCE = 1e-5


def _xy(data: dict[str, np.ndarray], inputs: Sequence[str], corner: str, split: str) -> tuple[np.ndarray, np.ndarray]:
    mask = data["split"] == split
    x = np.column_stack([data[n][mask] for n in inputs]).astype(np.float64)
    return x, data[f"zu_dot_{corner}"][mask].astype(np.float64)


def ort_predict(path: Path, x: np.ndarray) -> np.ndarray:
    """A model file's outputs for rows ``x`` with onnxruntime (one batch)."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return sess.run(None, {sess.get_inputs()[0].name: x.astype(np.float32)})[0]


def train_corner_models(data: dict[str, np.ndarray], manifest: dict, out_dir: str | Path,
                        cfg: TrainConfig | None = None, inputs: Sequence[str] = VIRTUAL_SENSOR_INPUTS,
                        on_epoch: Callable[[str, int, float, float], None] | None = None) -> list[CornerMetrics]:
    """Train FL, FR, RL, RR; write ``{corner}.onnx``, ``metrics.json``, ``sensor_metrics.csv`` and the card."""
    cfg = cfg or TrainConfig()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[CornerMetrics] = []
    checks: dict[str, float] = {}
    for corner in CORNERS:
        xtr, ytr = _xy(data, inputs, corner, "train")
        xva, yva = _xy(data, inputs, corner, "val")
        xte, yte = _xy(data, inputs, corner, "test")
        cb = (lambda e, t, v, c=corner: on_epoch(c, e, t, v)) if on_epoch else None
        w = train_mlp(xtr, ytr, xva, yva, cfg, on_epoch=cb)
        p_val, p_test = w.predict(xva)[:, 0], w.predict(xte)[:, 0]
        m = corner_metrics(corner, "random", yva, p_val, yte, p_test)
        rows.append(m)
        meta = {"corner": corner, "dataset_hash": manifest.get("content_hash", ""), "split": "random",
                "metrics": {k: v for k, v in asdict(m).items() if isinstance(v, float)},
                "best_epoch": w.best_epoch, "train_config": asdict(cfg),
                # the random split trains on every scenario
                **metadata_entries(manifest.get("scenarios", []), manifest)}
        path = save_onnx(mlp_to_onnx(w, inputs, [f"zu_dot_{corner}"], meta), out / f"{corner}.onnx")
        diff = float(np.max(np.abs(ort_predict(path, xte)[:, 0] - torch_predict(w, xte)[:, 0])))
        if diff > ORT_TOLERANCE:
            raise RuntimeError(f"{path}: onnxruntime differs from torch by {diff:.2e} on the test set")
        checks[corner] = diff
    write_metrics_csv(rows, out / "sensor_metrics.csv")
    summary = {"metrics": [asdict(r) for r in rows], "ort_vs_torch_max_abs": checks,
               "inputs": list(inputs), "dataset": {k: manifest.get(k) for k in ("content_hash", "rows", "spec")},
               "train_config": asdict(cfg)}
    with atomic_path(out / "metrics.json") as tmp:
        tmp.write_text(json.dumps(summary, indent=2) + "\n")
    _plot_dataset_window(data, out, inputs)
    write_model_card(out, rows, summary)
    return rows


def _plot_dataset_window(data: dict[str, np.ndarray], out: Path, inputs: Sequence[str], scenario: int = 4,
                         seconds: float = 5.0) -> None:
    """Figures 2.6-2.7: a stretch of one scenario (angled, 20 km/h in the thesis set), actual vs estimated."""
    sensor = VirtualSensor.load(out)
    if not np.any(data["scenario"] == scenario):
        scenario = int(data["scenario"][0])
    mask = data["scenario"] == scenario
    t = data["time"][mask]
    keep = t < t[0] + seconds
    x = np.column_stack([data[n][mask][keep] for n in inputs])
    est = np.array([sensor.estimate(row).zu_dot for row in x])
    truth = {c: data[f"zu_dot_{c}"][mask][keep] for c in CORNERS}
    estimate = {c: est[:, i] for i, c in enumerate(CORNERS)}
    plot_time_series(t[keep], truth, estimate, ("fl", "fr"), out / "fig_2_6_front.png",
                     f"Virtual sensor, front wheels (dataset scenario {scenario})")
    plot_time_series(t[keep], truth, estimate, ("rl", "rr"), out / "fig_2_7_rear.png",
                     f"Virtual sensor, rear wheels (dataset scenario {scenario})")


def write_model_card(out: Path, rows: Sequence[CornerMetrics], summary: dict) -> Path:
    ds = summary["dataset"]
    cfg = summary["train_config"]
    text = f"""# Virtual sensor: thesis network, one per corner

What it estimates: the vertical velocity of each wheel (unsprung mass) [m/s], from
{len(summary['inputs'])} signals on the CAN bus, in this order: {', '.join(summary['inputs'])}.

Architecture (thesis Table 2.3): z-score normalisation (inside the ONNX graph), FC
{' - FC '.join(str(h) for h in cfg['hidden'])} with ReLU, FC 1; MSE loss. Adam, learning rate
{cfg['learning_rate']}, x{cfg['lr_drop_factor']} every {cfg['lr_drop_every']} epochs, L2 {cfg['l2']},
{cfg['epochs']} epochs, batch {cfg['batch_size']}, seed {cfg['seed']}; the epoch with the lowest validation
loss is kept.

Data: `rig dataset` (passive car; 4 roads x 3 speeds; Table 2.2 durations; first 10 s dropped),
{ds.get('rows')} samples at 100 Hz, random split 0.6 / 0.2 / 0.2, content hash `{ds.get('content_hash')}`.

{table_2_4_markdown(rows, "Metrics (random split, as the thesis)")}
The random split puts neighbouring 100 Hz samples of the same run on both sides of the split,
so it flatters every model; see the split by scenario in the evaluation report.

onnxruntime vs torch on the test set, max abs difference: {', '.join(f"{c.upper()} {v:.1e}"
    for c, v in summary['ort_vs_torch_max_abs'].items())} m/s.

Plots: `fig_2_6_front.png`, `fig_2_7_rear.png`.
"""
    dest = out / "MODEL_CARD.md"
    with atomic_path(dest) as tmp:
        tmp.write_text(text)
    return dest
