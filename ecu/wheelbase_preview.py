"""The sensor's own front-wheel estimates one wheelbase ago: the road the rear wheels are on now.

Why: the body shows the four suspension forces in only three modes (heave, roll, pitch). The
fourth, warp (FL - FR - RL + RR), moves a rigid body not at all, so no estimate from a body IMU sees
it: with the corpus-trained hybrid the warp part of the wheel velocities had an R^2 of about 0 on
random roads and held 40-80 % of the error, while heave scored 0.9-0.96. The rear wheels roll over
the front wheels' tracks one wheelbase later, so what the front wheels did then is what drives the
rear wheels now; with it the roll mode splits into its front and rear parts, and the warp mode
follows. The ECU keeps its own front estimates in a ring buffer and hands a model that asks for
them the one from ``wheelbase / speed`` ago (``preview_zu_dot_rl``, ``preview_zu_dot_rr``, [m/s]).

The same class builds the values offline (rig/sensor/), fed either the truth (training) or the
model's own estimates (evaluation, exactly as the ECU does cycle by cycle).
"""

from __future__ import annotations

import math

import numpy as np

from ecu.calibration import EcuCalibration

PREVIEW_INPUTS = ("preview_zu_dot_rl", "preview_zu_dot_rr")
MIN_SPEED_MPS = 1.0
"""Below this the delay grows past the buffer (and a wheel's track is no longer its predecessor's): value 0."""


def wheelbase_m(cal: EcuCalibration) -> float:
    """Front to rear axle [m] from the calibrated lever arms (FL and RL)."""
    return cal.corner_x_m[0] - cal.corner_x_m[2]


class WheelbasePreview:
    """A ring buffer of the front wheels' recorded velocities, read one wheelbase back at the current speed."""

    def __init__(self, cal: EcuCalibration | None = None) -> None:
        self.cal = cal or EcuCalibration()
        self._span = wheelbase_m(self.cal) / self.cal.cycle_s  # delay [cycles] = span / speed [m/s]
        self._cap = math.ceil(self._span / MIN_SPEED_MPS) + 2
        self._left = [0.0] * self._cap
        self._right = [0.0] * self._cap
        self.reset()

    def reset(self) -> None:
        """Forget the history (the sensor's inputs were lost: the car may have moved on unseen)."""
        self._count = 0

    def delay_cycles(self, speed_mps: float | None) -> int:
        """How many cycles back the front wheels were where the rear wheels are now (0: unknown)."""
        if speed_mps is None or not speed_mps >= MIN_SPEED_MPS:
            return 0
        return max(1, round(self._span / speed_mps))

    def value(self, speed_mps: float | None) -> tuple[float, float]:
        """(left, right) front velocity one wheelbase ago [m/s]; 0 when unknown (too slow, too soon)."""
        d = self.delay_cycles(speed_mps)
        if d == 0 or d > self._count or d > self._cap:
            return 0.0, 0.0
        i = (self._count - d) % self._cap
        return self._left[i], self._right[i]

    def record(self, front_left_mps: float, front_right_mps: float) -> None:
        """This cycle's front-wheel velocities (the sensor's estimate, or the filter's when it has none)."""
        i = self._count % self._cap
        self._left[i] = front_left_mps
        self._right[i] = front_right_mps
        self._count += 1


def preview_columns(front: np.ndarray, speed_mps: np.ndarray, cal: EcuCalibration | None = None) -> np.ndarray:
    """(n, 2) preview values over a run whose front velocities (n, 2) are known in advance (training: the truth).

    The ring buffer's reading, for every cycle at once: cycle k reads the value recorded ``d`` cycles
    before it (:meth:`WheelbasePreview.delay_cycles`, the same rounding), 0 where ``d`` is 0 or reaches
    back before the run's start.
    """
    p = WheelbasePreview(cal)
    front = np.asarray(front, dtype=np.float64).reshape(-1, 2)
    v = np.asarray(speed_mps, dtype=np.float64).reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.where(v >= MIN_SPEED_MPS, np.maximum(1, np.round(p._span / v)), 0).astype(np.int64)
    k = np.arange(v.size)
    ok = (d > 0) & (d <= k) & (d <= p._cap)
    out = np.zeros((v.size, 2))
    out[ok] = front[(k - d)[ok]]
    return out
