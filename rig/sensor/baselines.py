"""Baselines that say what a virtual-sensor figure is worth: the causal Kalman filter (with the true
parameters and with +-10 % errors in them) and a predictor that reads no input at all.

The time-interpolation predictor ignores every sensor: for a validation or test row of the thesis's
random split it interpolates, in time, the targets of the training rows of the same run. At 100 Hz
those neighbours are 10 ms away, so it scores well on the random split; the figure is the share of
the random split's R^2 that is leak, not sensing. On the split by scenario it cannot predict
anything (the left-out run has no training rows): that split measures what a sensor is worth on a
road it has not seen.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dbc.vocabulary import CORNERS
from rig.sensor.compare import kalman_rows
from rig.sensor.metrics import mae, r2, rmse
from rig.sensor.studies import StudyRow

MODEL_ERROR = 0.10
NAMES = ("interpolation", "kalman", "kalman+10%", "kalman-10%")


def interpolation_estimate(data: dict[str, np.ndarray]) -> np.ndarray:
    """Targets of every row interpolated in time from the training rows of its own scenario (n, 4)."""
    est = np.full((data["time"].size, 4), np.nan)
    train = data["split"] == "train"
    for sid in np.unique(data["scenario"]):
        run = data["scenario"] == sid
        src = np.flatnonzero(run & train)
        src = src[np.argsort(data["time"][src])]
        dst = np.flatnonzero(run)
        for i, c in enumerate(CORNERS):
            est[dst, i] = np.interp(data["time"][dst], data["time"][src], data[f"zu_dot_{c}"][src])
    return est


def interpolation_rows(data: dict[str, np.ndarray]) -> list[StudyRow]:
    """The input-free predictor on the random split (validation and test rows)."""
    est = interpolation_estimate(data)
    val, test = data["split"] == "val", data["split"] == "test"
    rows = []
    for i, c in enumerate(CORNERS):
        y = data[f"zu_dot_{c}"]
        rows.append(StudyRow("random split", "interpolation", c, rmse(y[val], est[val, i]),
                             rmse(y[test], est[test, i]), r2(y[test], est[test, i]), mae(y[test], est[test, i])))
    return rows


def baseline_rows(data: dict[str, np.ndarray]) -> list[StudyRow]:
    """Every baseline on both splits (the interpolation predictor on the random split only)."""
    return [*interpolation_rows(data), *kalman_rows(data), *kalman_rows(data, MODEL_ERROR, "kalman+10%"),
            *kalman_rows(data, -MODEL_ERROR, "kalman-10%")]


def markdown(rows: Sequence[StudyRow]) -> str:
    """Mean test RMSE [m/s] and R^2 over corners (and left-out scenarios) per baseline and split."""
    lines = ["### Baselines: causal Kalman filter and an input-free predictor (mean over corners)", "",
             "| baseline | random split RMSE [m/s] | random R^2 | by scenario RMSE [m/s] | by scenario R^2 |",
             "|---|---|---|---|---|"]
    for name in NAMES:
        rnd = [r for r in rows if r.variant == name and r.table == "random split"]
        scn = [r for r in rows if r.variant == name and r.table.startswith("scenario")]
        if not rnd:
            continue
        by = (f"{np.mean([r.test_rmse for r in scn]):.4f} | {np.mean([r.r2 for r in scn]):.3f}" if scn
              else "- | - (no training rows in a left-out run)")
        lines.append(f"| {name} | {np.mean([r.test_rmse for r in rnd]):.4f} | {np.mean([r.r2 for r in rnd]):.3f} "
                     f"| {by} |")
    return "\n".join(lines) + "\n"
