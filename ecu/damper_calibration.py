"""The ECU's inverse damper map: desired damping coefficient -> valve current.

A production ECU is flashed with a damper characteristic measured on a dyno;
it is an approximation of the damper actually fitted. This calibration is
such a table: the low-speed damping coefficient of each axle at seven valve
currents, as a dyno measured them (2-4 % below the fitted damper's
characteristic between the end points, rounded to 50 N s/m), so the ECU's map
is close to, but not exactly, the plant's. Between points it interpolates linearly; outside the
range it saturates at 0.3 / 1.6 A.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from ecu.errors import ControllerError

CAL_CURRENTS_A = (0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.6)
CAL_FRONT_NSPM = (1000.0, 1400.0, 2000.0, 2750.0, 3550.0, 4450.0, 6000.0)
CAL_REAR_NSPM = (1200.0, 1700.0, 2400.0, 3300.0, 4250.0, 5350.0, 7200.0)


@dataclass(frozen=True)
class DamperCalibration:
    """Current -> low-speed damping coefficient table per axle (front: FL, FR; rear: RL, RR)."""

    currents_a: tuple[float, ...] = CAL_CURRENTS_A
    front_nspm: tuple[float, ...] = CAL_FRONT_NSPM
    rear_nspm: tuple[float, ...] = CAL_REAR_NSPM

    def __post_init__(self) -> None:
        for name in ("front_nspm", "rear_nspm"):
            c = np.asarray(getattr(self, name))
            if c.shape != np.asarray(self.currents_a).shape or np.any(np.diff(c) <= 0):
                raise ControllerError(f"damper calibration '{name}' must rise strictly with current, one value "
                                      "per calibration current")
        if np.any(np.diff(self.currents_a) <= 0):
            raise ControllerError("damper calibration currents must rise strictly")

    @property
    def range_nspm(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(min, max) coefficient of the front and the rear axle."""
        return (self.front_nspm[0], self.front_nspm[-1]), (self.rear_nspm[0], self.rear_nspm[-1])

    def current_for(self, coefficient_nspm: np.ndarray) -> np.ndarray:
        """Valve currents [A] for desired coefficients of FL, FR, RL, RR (saturating)."""
        c = np.asarray(coefficient_nspm, dtype=np.float64)
        out = np.empty(4)
        out[:2] = np.interp(c[:2], self.front_nspm, self.currents_a)
        out[2:] = np.interp(c[2:], self.rear_nspm, self.currents_a)
        return out

    def coefficient_at(self, current_a: np.ndarray) -> np.ndarray:
        """The calibration's coefficients at given currents (its forward map): FL FR RL RR on the last axis,
        one cycle (4,) or a whole run (n, 4)."""
        i = np.asarray(current_a, dtype=np.float64)
        return np.concatenate([np.interp(i[..., :2], self.currents_a, self.front_nspm),
                               np.interp(i[..., 2:], self.currents_a, self.rear_nspm)], axis=-1)


def interp_scalar(x: float, xp: tuple[float, ...], fp: tuple[float, ...]) -> float:
    """``np.interp(x, xp, fp)`` for one finite or NaN ``x`` and increasing ``xp``, step for step as numpy
    computes it (saturating at both ends, the table's value at a breakpoint), so the result is the same double."""
    if x != x:
        return x
    if x < xp[0]:
        return fp[0]
    if x > xp[-1]:
        return fp[-1]
    j = bisect_right(xp, x) - 1
    if j == len(xp) - 1 or xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return slope * (x - xp[j]) + fp[j]
