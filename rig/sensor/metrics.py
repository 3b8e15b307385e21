"""Virtual-sensor metrics (thesis section 2.3.1) and their tables and plots.

RMSE (eq. 2.2), R^2 (eq. 2.3) and MAE, per corner and split, written as
``sensor_metrics.csv`` and as a Markdown table in the layout of Table 2.4, with
the thesis's own figures beside ours; time-series plots like Figures 2.6-2.7.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from common.stats import rms

THESIS_TABLE_2_4 = {  # validation RMSE, test RMSE, R^2, MAE (m/s)
    "fl": (0.093, 0.087, 0.957, 0.062), "fr": (0.083, 0.081, 0.970, 0.056),
    "rl": (0.067, 0.068, 0.978, 0.047), "rr": (0.070, 0.067, 0.982, 0.047),
}


@dataclass(frozen=True)
class CornerMetrics:
    corner: str
    split: str
    val_rmse: float
    test_rmse: float
    r2: float
    mae: float


def rmse(y: np.ndarray, p: np.ndarray) -> float:
    return rms(np.asarray(y) - np.asarray(p))


def r2(y: np.ndarray, p: np.ndarray) -> float:
    y = np.asarray(y)
    return float(1.0 - np.sum((y - np.asarray(p)) ** 2) / np.sum((y - y.mean()) ** 2))


def mae(y: np.ndarray, p: np.ndarray) -> float:
    return float(np.mean(np.abs(np.asarray(y) - np.asarray(p))))


def corner_metrics(corner: str, split: str, y_val: np.ndarray, p_val: np.ndarray, y_test: np.ndarray,
                   p_test: np.ndarray) -> CornerMetrics:
    """R^2 and MAE on the test set, as the thesis reports them."""
    return CornerMetrics(corner, split, rmse(y_val, p_val), rmse(y_test, p_test), r2(y_test, p_test),
                         mae(y_test, p_test))


def write_metrics_csv(rows: Sequence[CornerMetrics], path: str | Path, model: str = "thesis-mlp") -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["model", "corner", "split", "val_rmse_mps", "test_rmse_mps", "r2", "mae_mps"])
    for m in rows:
        w.writerow([model, m.corner, m.split, f"{m.val_rmse:.5f}", f"{m.test_rmse:.5f}", f"{m.r2:.4f}", f"{m.mae:.5f}"])
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())


def table_2_4_markdown(rows: Sequence[CornerMetrics], title: str) -> str:
    """Table 2.4's layout: per corner, validation and test RMSE, R^2, MAE; thesis values beside ours."""
    lines = [f"### {title}", "",
             "| corner | split | val RMSE [m/s] | test RMSE [m/s] | R^2 | MAE [m/s] "
             "| thesis val / test RMSE, R^2, MAE |",
             "|---|---|---|---|---|---|---|"]
    for m in rows:
        t = THESIS_TABLE_2_4.get(m.corner)
        ref = f"{t[0]:.3f} / {t[1]:.3f}, {t[2]:.3f}, {t[3]:.3f}" if t and m.split == "random" else "-"
        lines.append(f"| {m.corner.upper()} | {m.split} | {m.val_rmse:.4f} | {m.test_rmse:.4f} | {m.r2:.4f} | "
                     f"{m.mae:.4f} | {ref} |")
    return "\n".join(lines) + "\n"


def plot_time_series(time_s: np.ndarray, truth: Mapping[str, np.ndarray], estimate: Mapping[str, np.ndarray],
                     corners: Sequence[str], path: str | Path, title: str) -> Path:
    """True and estimated unsprung velocity over time, one panel per corner (Figures 2.6-2.7)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 2.6 * len(corners)), constrained_layout=True)
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(len(corners), 1, sharex=True))
    for ax, c in zip(axes, corners, strict=True):
        ax.plot(time_s, truth[c], lw=1.0, label="actual", color="black")
        ax.plot(time_s, estimate[c], lw=0.9, label="virtual sensor", color="tab:orange", alpha=0.9)
        ax.set_ylabel(f"zu_dot {c.upper()} [m/s]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    dest = Path(path)
    with atomic_path(dest) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return dest
