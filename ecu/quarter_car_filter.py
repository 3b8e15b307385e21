"""A causal quarter-car Kalman filter per corner: the ECU's cheap physics estimate of zu_dot.

Why in the ECU: it needs no training and cannot leave a training domain, so it serves twice:
as an input a hybrid virtual sensor corrects (``kf_zu_dot_*``, ecu/derived_inputs.py) and as the
cross-check of the out-of-domain guard. States per corner: suspension compression zu - zs, body
velocity zs_dot, tyre compression zu - zr, wheel velocity zu_dot; the road velocity is white
process noise. Measurements: the body's vertical acceleration above the wheel (heave acceleration
plus roll and pitch accelerations from a backward difference of the rates, times the lever arms)
and the body velocity from the ECU's leaky heave integrator. Steady-state gain from the discrete
Riccati equation. The car's masses and stiffnesses are calibration data (the reference vehicle's
documented values, entered as a calibrator would; tests check them against the plant's).
rig/sensor/kalman.py runs the same filter offline as a baseline.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ecu.body_velocity import HeaveState, corner_values, update_heave
from ecu.calibration import EcuCalibration

Corner4 = tuple[float, float, float, float]
TransferFunction = tuple[np.ndarray, np.ndarray]
"""(numerator, denominator) of a discrete filter, as scipy.signal.lfilter takes them."""


@dataclass(frozen=True)
class QuarterCarCalibration:
    """Per corner (FL, FR, RL, RR): the quarter car the filter believes in (SI units)."""

    sprung_kg: Corner4 = (528.590852742299, 528.590852742299, 353.059147257701, 353.059147257701)
    """The sprung mass each corner carries (static share of the body, from the CoG position)."""
    unsprung_kg: Corner4 = (50.0, 50.0, 50.0, 50.0)
    spring_npm: Corner4 = (25000.0, 25000.0, 30000.0, 30000.0)
    damping_nspm: Corner4 = (2500.0, 2500.0, 3000.0, 3000.0)
    """The passive reference damping (what the passive-equivalent current gives)."""
    tyre_npm: Corner4 = (270000.0, 270000.0, 270000.0, 270000.0)
    road_noise: float = 0.3
    """Road-velocity noise intensity [m^2/s^2 per sample]: the filter's one free number."""
    accel_std_mps2: float = 0.3
    velocity_std_mps: float = 0.05


def quarter_car_matrices(ms: float, mu: float, k: float, c: float,
                         kt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous A, road-velocity input G and measurement C ([accel, body velocity]) of a quarter car.

    States [zs - zu, zs_dot, zu - zr, zu_dot]; masses [kg], spring, tyre [N/m], damping [N s/m].
    The one definition: the ECU's filter and the offline baseline (rig/sensor/kalman.py) use it.
    """
    A = np.array([[0.0, -1.0, 0.0, 1.0],
                  [k / ms, -c / ms, 0.0, c / ms],
                  [0.0, 0.0, 0.0, 1.0],
                  [-k / mu, c / mu, -kt / mu, -c / mu]])
    G = np.array([[0.0], [0.0], [-1.0], [0.0]])
    C = np.array([A[1], [0.0, 1.0, 0.0, 0.0]])
    return A, G, C


def corner_matrices(cal: QuarterCarCalibration, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`quarter_car_matrices` of corner ``i`` of the calibration."""
    return quarter_car_matrices(cal.sprung_kg[i], cal.unsprung_kg[i], cal.spring_npm[i], cal.damping_nspm[i],
                                cal.tyre_npm[i])


@functools.lru_cache(maxsize=64)
def steady_state_gain(cal: QuarterCarCalibration, i: int, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (Ad, K, C) of corner ``i``, K the steady-state Kalman gain (read-only arrays).

    Cached: a filter is built per ECU start and per training run (thousands when a corpus is loaded),
    and the Riccati solution is the costly part of it.
    """
    A, G, C = corner_matrices(cal, i)
    Ad = scipy.linalg.expm(A * dt_s)
    Gd = G * dt_s
    Q = Gd @ Gd.T * cal.road_noise + 1e-12 * np.eye(4)
    R = np.diag([cal.accel_std_mps2 ** 2, cal.velocity_std_mps ** 2])
    P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Q, R)
    K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    for m in (Ad, K, C):
        m.setflags(write=False)
    return Ad, K, C


def corner_update(cal: QuarterCarCalibration, i: int, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(M, K) of corner ``i``: one cycle of its filter is x' = M x + K z, M = (I - K C) Ad."""
    ad, k, c = steady_state_gain(cal, i, dt_s)
    return (np.eye(4) - k @ c) @ ad, k


@functools.lru_cache(maxsize=16)
def corner_transfer_functions(cal: QuarterCarCalibration, dt_s: float) -> tuple[tuple[TransferFunction, ...], ...]:
    """Per corner, the (numerator, denominator) from each of its two measurements to its zu_dot estimate.

    The state after cycle k is (I - K C) Ad x(k-1) + K z(k), so the estimate (the 4th state) is a
    4th-order filter of each measurement: what :meth:`QuarterCarFilter.run` runs with lfilter.
    """
    from scipy.signal import ss2tf

    pick = np.zeros((1, 4))
    pick[0, 3] = 1.0
    out = []
    for i in range(4):
        m, k = corner_update(cal, i, dt_s)
        out.append(tuple(tuple(v.reshape(-1) for v in ss2tf(m, k[:, j:j + 1], pick @ m, pick @ k[:, j:j + 1]))
                         for j in range(2)))
    return tuple(out)


class CornerMeasurements:
    """The two measurements of each corner's filter (body acceleration, body velocity), FL FR RL RR.

    One place for them: the passive filter below and the damping-scheduled one
    (ecu/damped_quarter_car_filter.py) must see exactly the same measurements.
    """

    def __init__(self, cal: EcuCalibration) -> None:
        self.cal = cal
        self._z = np.empty(8)
        self.reset()

    def reset(self) -> None:
        self._heave = HeaveState()
        self._prev: tuple[float, float] | None = None

    def update(self, accel_z_mps2: float, roll_rate_rps: float, pitch_rate_rps: float) -> np.ndarray:
        """This cycle's measurements, (acceleration, velocity) per corner, in one array of 8 (reused)."""
        dt = self.cal.cycle_s
        if self._prev is None:
            p_dot = q_dot = 0.0
        else:
            p_dot, q_dot = (roll_rate_rps - self._prev[0]) / dt, (pitch_rate_rps - self._prev[1]) / dt
        self._prev = (roll_rate_rps, pitch_rate_rps)
        self._heave = update_heave(self._heave, accel_z_mps2, self.cal)
        acc = corner_values(accel_z_mps2, p_dot, q_dot, self.cal)  # per corner: body acceleration, then velocity
        vel = corner_values(self._heave.velocity_mps, roll_rate_rps, pitch_rate_rps, self.cal)
        self._z[:] = (acc[0], vel[0], acc[1], vel[1], acc[2], vel[2], acc[3], vel[3])
        return self._z

    @staticmethod
    def over_run(accel_z: np.ndarray, roll_rate: np.ndarray, pitch_rate: np.ndarray,
                 cal: EcuCalibration) -> np.ndarray:
        """The measurements (n, 8) of every cycle of one time-ordered run from rest: the same formulas, in
        the same order, as :meth:`update`, built at once."""
        from scipy.signal import lfilter

        a, p, q = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (accel_z, roll_rate, pitch_rate))
        dt = cal.cycle_s
        p_dot, q_dot = np.zeros_like(p), np.zeros_like(q)
        p_dot[1:], q_dot[1:] = (p[1:] - p[:-1]) / dt, (q[1:] - q[:-1]) / dt
        heave = lfilter([dt], [1.0, -cal.heave_leak_factor], a)  # update_heave's leaky integrator
        z = np.empty((a.size, 8))
        for i, (x, y) in enumerate(zip(cal.corner_x_m, cal.corner_y_m, strict=True)):
            z[:, 2 * i] = a + y * p_dot - x * q_dot
            z[:, 2 * i + 1] = heave + y * p - x * q
        return z


class QuarterCarFilter:
    """Four steady-state filters stepped once per ECU cycle from the IMU's heave, roll and pitch signals."""

    def __init__(self, cal: EcuCalibration | None = None, qc: QuarterCarCalibration | None = None) -> None:
        self.cal = cal or EcuCalibration()
        self.qc = qc or QuarterCarCalibration()
        mats = [corner_update(self.qc, i, self.cal.cycle_s) for i in range(4)]
        # One affine update for all four corners: x' = (I - K C) Ad x + K z, block-diagonal (16 states,
        # 8 measurements), two small products per cycle instead of a predict-correct pair per corner.
        self._M = scipy.linalg.block_diag(*[m for m, _ in mats])  # (16, 16)
        self._Kz = scipy.linalg.block_diag(*[k for _, k in mats])  # (16, 8)
        self._measure = CornerMeasurements(self.cal)
        self.reset()

    def reset(self) -> None:
        """Back to rest (the IMU was lost: the states no longer describe the car)."""
        self._state = np.zeros(16)  # four corners' states, one after the other
        self._measure.reset()

    def step(self, accel_z_mps2: float, roll_rate_rps: float, pitch_rate_rps: float) -> np.ndarray:
        """One cycle; the four zu_dot estimates [m/s], FL FR RL RR."""
        z = self._measure.update(accel_z_mps2, roll_rate_rps, pitch_rate_rps)
        self._state = self._M @ self._state + self._Kz @ z
        return self._state[3::4].copy()

    def run(self, accel_z: np.ndarray, roll_rate: np.ndarray, pitch_rate: np.ndarray) -> np.ndarray:
        """The estimates (n, 4) over one time-ordered run, from rest: what the ECU would compute cycle by cycle.

        The measurements of every cycle are built at once (the same formulas, in the same order, as
        :meth:`step`) and each corner's recurrence runs as two transfer functions. Why: a corpus of
        thousands of runs is loaded through this for training, and the per-cycle path spent most of
        that time in Python calls. Equal to stepping to rounding (about 1e-13 of the largest value), tested.
        """
        from scipy.signal import lfilter

        z = CornerMeasurements.over_run(accel_z, roll_rate, pitch_rate, self.cal)
        out = np.zeros((z.shape[0], 4))
        for i, corner in enumerate(corner_transfer_functions(self.qc, self.cal.cycle_s)):
            for j, (num, den) in enumerate(corner):
                out[:, i] += lfilter(num, den, z[:, 2 * i + j])
        self.reset()
        return out
