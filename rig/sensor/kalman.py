"""A model-based baseline: a Kalman filter on a quarter-car model per corner.

States (per corner): suspension compression zu - zs, body velocity zs_dot, tyre
compression zu - zr, wheel velocity zu_dot; the road velocity zr_dot is white
process noise. Measurements: the body's vertical acceleration above the wheel
(IMU heave acceleration plus the roll and pitch accelerations, differentiated
from the rates, times the lever arms) and the body velocity from the ECU's
leaky integrator. Steady-state gain from the discrete Riccati equation; the
one free number, the road-velocity noise intensity, is chosen on the training
scenarios' data. Everything is causal (the roll and pitch accelerations from a
backward difference), like the ECU. The model uses the reference vehicle's passive
parameters, which makes it an optimistic baseline: a real ECU knows them only roughly;
``model_error`` runs it with masses, stiffnesses and damping off by a given fraction.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from dbc.vocabulary import CORNERS
from ecu.body_velocity import HeaveState, update_heave
from ecu.calibration import EcuCalibration
from plant.scenario import SimConfig
from plant.vehicle_params import VehicleParams
from rig.sensor.metrics import rmse

DT_S = 1.0 / SimConfig().output_rate_hz
"""The dataset's sample period [s] (the plant's output rate, the DBC's cycle rate by default)."""
ROAD_NOISE_GRID = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
"""Candidate road-velocity noise intensities [m^2/s^2 per sample]."""


@dataclass(frozen=True)
class QuarterCar:
    sprung_kg: float
    unsprung_kg: float
    spring_npm: float
    damping_nspm: float
    tyre_npm: float

    @classmethod
    def corner(cls, vp: VehicleParams, i: int) -> QuarterCar:
        front = i < 2
        share = vp.sprung_cog_to_rear_m if front else vp.sprung_cog_to_front_m
        return cls(vp.sprung_mass_kg * share / vp.wheelbase_m / 2.0,
                   vp.unsprung_front_kg if front else vp.unsprung_rear_kg,
                   vp.spring_front_npm if front else vp.spring_rear_npm,
                   vp.damping_front_nspm if front else vp.damping_rear_nspm, vp.tyre_stiffness_npm)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Continuous A, noise input G (road velocity) and measurement C for [accel, velocity]."""
        from ecu.quarter_car_filter import quarter_car_matrices

        return quarter_car_matrices(self.sprung_kg, self.unsprung_kg, self.spring_npm, self.damping_nspm,
                                    self.tyre_npm)


def steady_state_filter(qc: QuarterCar, road_noise: float, meas_std: tuple[float, float] = (0.3, 0.05)):
    """Discrete (Ad, Kf, C) with Kf the steady-state Kalman gain."""
    A, G, C = qc.matrices()
    Ad = scipy.linalg.expm(A * DT_S)
    Gd = G * DT_S
    Q = Gd @ Gd.T * road_noise + 1e-12 * np.eye(4)
    R = np.diag(np.square(meas_std))
    P = scipy.linalg.solve_discrete_are(Ad.T, C.T, Q, R)
    K = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    return Ad, K, C


def backward_rate(x: np.ndarray, dt_s: float = DT_S) -> np.ndarray:
    """d/dt of a sampled signal from this sample and the one before (0 at the first): causal, as an ECU
    must be. ``np.gradient``'s central difference reads the next sample, a look-ahead no ECU has."""
    out = np.zeros_like(x, dtype=np.float64)
    out[1:] = np.diff(x) / dt_s
    return out


def corner_measurements(data: dict[str, np.ndarray], idx: np.ndarray, i: int,
                        cal: EcuCalibration) -> np.ndarray:
    """[body acceleration, body velocity] above corner i for the time-ordered rows ``idx`` (causal)."""
    x, y = cal.corner_x_m[i], cal.corner_y_m[i]
    p_dot = backward_rate(data["roll_rate"][idx])
    q_dot = backward_rate(data["pitch_rate"][idx])
    acc = data["accel_z"][idx] + y * p_dot - x * q_dot
    heave, v = HeaveState(), np.empty(idx.size)
    for k, a in enumerate(data["accel_z"][idx]):
        heave = update_heave(heave, float(a), cal)
        v[k] = heave.velocity_mps
    vel = v + y * data["roll_rate"][idx] - x * data["pitch_rate"][idx]
    return np.column_stack([acc, vel])


def run_filter(meas: np.ndarray, Ad: np.ndarray, K: np.ndarray, C: np.ndarray) -> np.ndarray:
    """zu_dot estimates over one time-ordered run."""
    xs = np.zeros(4)
    out = np.empty(len(meas))
    for k, z in enumerate(meas):
        xp = Ad @ xs
        xs = xp + K @ (z - C @ xp)
        out[k] = xs[3]
    return out


def with_model_error(qc: QuarterCar, error: float) -> QuarterCar:
    """The quarter car as an ECU might believe it: masses and damping ``1 + error`` times, stiffnesses
    ``1 - error`` times the truth (both directions of error make the model's modes wrong)."""
    return QuarterCar(qc.sprung_kg * (1 + error), qc.unsprung_kg * (1 + error), qc.spring_npm * (1 - error),
                      qc.damping_nspm * (1 + error), qc.tyre_npm * (1 - error))


def estimate(data: dict[str, np.ndarray], road_noise: float, scenarios: Sequence[int] | None = None,
             vp: VehicleParams | None = None, model_error: float = 0.0) -> np.ndarray:
    """zu_dot estimates (n, 4) for every row of the given scenarios (NaN elsewhere)."""
    vp = vp or VehicleParams()
    cal = EcuCalibration()
    est = np.full((data["time"].size, 4), np.nan)
    scen = np.unique(data["scenario"]) if scenarios is None else scenarios
    for i in range(4):
        Ad, K, C = steady_state_filter(with_model_error(QuarterCar.corner(vp, i), model_error), road_noise)
        for sid in scen:
            idx = np.flatnonzero(data["scenario"] == sid)
            est[idx, i] = run_filter(corner_measurements(data, idx, i, cal), Ad, K, C)
    return est


def tune(data: dict[str, np.ndarray], scenarios: Sequence[int]) -> float:
    """The road-noise intensity with the lowest RMSE over the given (training) scenarios."""
    mask = np.isin(data["scenario"], scenarios)
    truth = np.column_stack([data[f"zu_dot_{c}"] for c in CORNERS])[mask]
    best = min(ROAD_NOISE_GRID, key=lambda q: rmse(truth, estimate(data, q, scenarios)[mask]))
    return float(best)
