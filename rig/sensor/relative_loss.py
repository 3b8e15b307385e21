"""The relative loss: each corner's squared error scaled by how much that corner moves in its scenario.

Why: the sensor is judged by R^2 per corner and scenario, averaged over them (docs/virtual-sensor.md),
so a quiet road's error counts as much as a rough road's once divided by its variance. The moving
corners of the evaluation sets have true velocities of 0.05-0.47 m/s RMS: a plain mean squared error
lets the roughest outweigh the quietest up to 90 times (their variances' ratio), and the network
spends itself on the rough roads.
Dividing by the variance itself (``power`` 1) copies the metric exactly; measured, it raised the worst
cases but cost the held-out mean. Dividing by the RMS (``power`` 0.5) is the middle way that was
measured best (600 scenarios, docs/virtual-sensor.md: R^2 thesis 0.822 -> 0.845 and held-out
0.818 -> 0.831 against the mean squared error; with power 1: 0.822 and 0.804; on all 2986 scenarios,
the shipped sensor: 0.868 -> 0.875 and 0.841 -> 0.862).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LOSSES", "RelativeLoss"]


@dataclass(frozen=True)
class RelativeLoss:
    """Loss weights 1 / max(RMS, floor)^(2 power) per corner and scenario, scaled to a mean of 1."""

    floor_mps: float = 0.05
    """The smallest RMS [m/s] a corner is scaled by: an almost still corner (a one-sided pothole's other
    side) would otherwise outweigh every other row."""
    power: float = 0.5
    """0.5 divides the squared error by the RMS, 1 by the variance (R^2's own scaling)."""

    def __post_init__(self) -> None:
        if not (self.floor_mps > 0.0 and self.power > 0.0):
            raise ValueError(f"the relative loss needs floor_mps > 0 and power > 0, got {self.floor_mps:g} and "
                             f"{self.power:g}")

    def weights(self, y: np.ndarray, scenario: np.ndarray) -> np.ndarray:
        """Weights of y's shape (rows, corners) for the true velocities ``y`` [m/s] of the rows' ``scenario``."""
        y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
        _, group = np.unique(scenario, return_inverse=True)
        count = np.bincount(group)[:, None]
        mean = np.column_stack([np.bincount(group, weights=c) for c in y.T]) / count
        var = np.column_stack([np.bincount(group, weights=c * c) for c in y.T]) / count - mean ** 2
        per = np.maximum(var, self.floor_mps ** 2) ** -self.power
        w = per[group].astype(np.float32)
        return w / w.mean()

    def describe(self) -> str:
        return f"relative (squared error / max(RMS, {self.floor_mps:g} m/s)^{2 * self.power:g} per corner and scenario)"


LOSSES: dict[str, RelativeLoss | None] = {"mse": None, "relative": RelativeLoss()}
"""``rig train --corpus --loss``: the plain mean squared error, or the relative loss."""
