"""The quarter-car filter scheduled on the damping the ECU commands: a physics estimate meant for a law's damping.

Why: the passive filter (ecu/quarter_car_filter.py) believes in the passive damping, 2500 N s/m at
the front. Under a comfort law the dampers run at 1000-3500 N s/m, and the body acceleration it
measures is c (zu_dot - zs_dot) / ms plus the spring's share: with the wrong c it reads the
suspension velocity wrongly by the same factor. The ECU knows every current it commanded, so this
filter takes each corner's damping from them: the valve's first-order lag applied to the last
command, the ECU's own current -> coefficient table (ecu/damper_calibration.py), and the
steady-state gain of the quarter car with that damping, precomputed on a geometric grid of
coefficients (a gain-scheduled filter; the nearest grid point is used). Same states, measurements
and noise as the passive filter; with the passive-equivalent current throughout it is that filter
up to the grid's spacing (tested). In the loop under the comfort law it errs about as much as the
passive filter (docs/virtual-sensor.md, "The damping the ECU commanded").
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from ecu.calibration import EcuCalibration
from ecu.damper_calibration import DamperCalibration, interp_scalar
from ecu.quarter_car_filter import CornerMeasurements, QuarterCarCalibration, corner_update


@dataclass(frozen=True)
class DampingSchedule:
    """How the filter follows the damper (SI units)."""

    valve_lag_s: float = 0.010
    """The valve's first-order time constant (the damper supplier's figure, REFERENCES.md)."""
    grid_points: int = 48
    """Coefficients on the grid, geometric from ``grid_low_nspm`` to ``grid_high_nspm``."""
    grid_low_nspm: float = 700.0
    grid_high_nspm: float = 8000.0


@functools.lru_cache(maxsize=8)
def scheduled_gains(qc: QuarterCarCalibration, dt_s: float, s: DampingSchedule
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
    """The grid [N s/m] and, per corner and grid point, M (4, G, 4, 4), K (4, G, 4, 2) and the rows [M | K]
    as tuples of floats (the ECU's cycle runs on floats).

    Cached: 4 x 48 Riccati solutions take about a second, and a corpus builds a filter per run.
    """
    grid = np.geomspace(s.grid_low_nspm, s.grid_high_nspm, s.grid_points)
    m = np.empty((4, s.grid_points, 4, 4))
    k = np.empty((4, s.grid_points, 4, 2))
    for i in range(4):
        for j, c in enumerate(grid):
            damping = list(qc.damping_nspm)
            damping[i] = float(c)
            m[i, j], k[i, j] = corner_update(replace(qc, damping_nspm=tuple(damping)), i, dt_s)
    rows = tuple(tuple(tuple(tuple(float(v) for v in (*m[i, j, r], *k[i, j, r])) for r in range(4))
                       for j in range(s.grid_points)) for i in range(4))
    for a in (grid, m, k):
        a.setflags(write=False)
    return grid, m, k, rows


class DampedQuarterCarFilter:
    """Four quarter-car filters, each corner's gain chosen every cycle by the damping its valve has."""

    def __init__(self, cal: EcuCalibration | None = None, qc: QuarterCarCalibration | None = None,
                 damper: DamperCalibration | None = None, schedule: DampingSchedule | None = None) -> None:
        self.cal = cal or EcuCalibration()
        self.qc = qc or QuarterCarCalibration()
        self.damper = damper or DamperCalibration()
        self.schedule = schedule or DampingSchedule()
        s = self.schedule
        self.grid_nspm, self._m, self._k, self._rows = scheduled_gains(self.qc, self.cal.cycle_s, s)
        self._log_low = math.log(s.grid_low_nspm)
        self._log_step = (math.log(s.grid_high_nspm) - self._log_low) / (s.grid_points - 1)
        self._lag_gain = 1.0 - math.exp(-self.cal.cycle_s / s.valve_lag_s)
        self._tables = ((tuple(self.damper.currents_a), tuple(self.damper.front_nspm)),) * 2 + \
                       ((tuple(self.damper.currents_a), tuple(self.damper.rear_nspm)),) * 2
        self._measure = CornerMeasurements(self.cal)
        self.reset()

    def reset(self) -> None:
        """Back to rest, the valves at the passive-equivalent current."""
        self._state = [[0.0] * 4 for _ in range(4)]
        self._valve_a = [self.cal.failsafe_current_a] * 4
        self._measure.reset()

    def grid_index(self, coefficient_nspm: np.ndarray) -> np.ndarray:
        """The nearest grid point (in log) of each coefficient, clipped to the grid."""
        j = np.rint((np.log(coefficient_nspm) - self._log_low) / self._log_step)
        return np.clip(j, 0, self.schedule.grid_points - 1).astype(np.int64)

    def step(self, accel_z_mps2: float, roll_rate_rps: float, pitch_rate_rps: float,
             command_a: np.ndarray) -> list[float]:
        """One cycle; ``command_a`` the currents commanded last cycle (FL FR RL RR); the four zu_dot [m/s].

        On Python floats (the same products as :meth:`run`'s compiled loop, to rounding): four corners of
        a 4-state filter cost less so than as array calls.
        """
        z = self._measure.update(accel_z_mps2, roll_rate_rps, pitch_rate_rps).tolist()
        g, low, step, top = self._lag_gain, self._log_low, self._log_step, self.schedule.grid_points - 1
        out = []
        for c in range(4):
            v = self._valve_a[c] + g * (float(command_a[c]) - self._valve_a[c])
            self._valve_a[c] = v
            coef = interp_scalar(v, *self._tables[c])
            j = min(max(round((math.log(coef) - low) / step), 0), top)
            x0, x1, x2, x3 = self._state[c]
            a, b = z[2 * c], z[2 * c + 1]
            x = [r[0] * x0 + r[1] * x1 + r[2] * x2 + r[3] * x3 + r[4] * a + r[5] * b for r in self._rows[c][j]]
            self._state[c] = x
            out.append(x[3])
        return out

    def run(self, accel_z: np.ndarray, roll_rate: np.ndarray, pitch_rate: np.ndarray,
            command_a: np.ndarray) -> np.ndarray:
        """The estimates (n, 4) over one time-ordered run from rest, ``command_a`` (n, 4) the currents
        commanded before each row: what :meth:`step` gives cycle by cycle (tested), in one compiled
        loop, because a corpus of thousands of runs is loaded through this for training."""
        z = CornerMeasurements.over_run(accel_z, roll_rate, pitch_rate, self.cal)
        cmd = np.asarray(command_a, dtype=np.float64).reshape(-1, 4)
        valve = np.empty_like(cmd)
        v = np.full(4, self.cal.failsafe_current_a)
        for n in range(cmd.shape[0]):  # the lag: 4 values a row, cheap next to the filter
            v = v + self._lag_gain * (cmd[n] - v)
            valve[n] = v
        j = self.grid_index(self.damper.coefficient_at(valve))
        self.reset()
        return _scheduled_run(self._m, self._k, j, z)


def _scheduled_loop(m: np.ndarray, k: np.ndarray, j: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Each corner's x' = M[j] x + K[j] z over the run; written for numba (plain loops, no temporaries)."""
    n = z.shape[0]
    out = np.zeros((n, 4))
    x = np.zeros(4)
    y = np.zeros(4)
    for c in range(4):
        x[:] = 0.0
        for t in range(n):
            g = j[t, c]
            a, b = z[t, 2 * c], z[t, 2 * c + 1]
            for r in range(4):
                y[r] = (m[c, g, r, 0] * x[0] + m[c, g, r, 1] * x[1] + m[c, g, r, 2] * x[2] + m[c, g, r, 3] * x[3]
                        + k[c, g, r, 0] * a + k[c, g, r, 1] * b)
            x[:] = y
            out[t, c] = x[3]
    return out


@functools.cache
def _compiled_loop():  # type: ignore[no-untyped-def]
    """numba's compiled :func:`_scheduled_loop`, built on first use: the ECU's own cycle never needs it."""
    import numba

    return numba.njit(cache=True)(_scheduled_loop)


def _scheduled_run(m: np.ndarray, k: np.ndarray, j: np.ndarray, z: np.ndarray) -> np.ndarray:
    return _compiled_loop()(np.ascontiguousarray(m), np.ascontiguousarray(k), np.ascontiguousarray(j),
                            np.ascontiguousarray(z))
