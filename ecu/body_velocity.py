"""Body vertical velocity above each wheel from the IMU (no wheel sensors needed).

Heave velocity is the vertical acceleration integrated by a leaky integrator
(a pure integrator would drift on any accelerometer bias); the corner velocity
adds the rotation: zs_dot_i = v_heave + y_i p - x_i q, the same small-angle
kinematics as the plant (roll left-up positive, pitch nose-down positive).
The law's integrator may first remove the acceleration's slow mean (a DC blocker,
``EcuCalibration.law_bias_time_s``), so an accelerometer bias decays instead of
holding the velocity at bias times leak time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ecu.calibration import EcuCalibration


@dataclass(frozen=True)
class HeaveState:
    """Integrator state: heave velocity [m/s] and the DC blocker's mean of the acceleration [m/s^2]."""

    velocity_mps: float = 0.0
    accel_mean_mps2: float = 0.0


def update_heave(state: HeaveState, accel_z_mps2: float, cal: EcuCalibration) -> HeaveState:
    """One cycle of the leaky integrator v_k = lambda v_(k-1) + a_k dt, lambda = exp(-dt / tau)."""
    return HeaveState(cal.heave_leak_factor * state.velocity_mps + accel_z_mps2 * cal.cycle_s)


def update_blocked_heave(state: HeaveState, accel_z_mps2: float, cal: EcuCalibration) -> HeaveState:
    """One cycle of the law's integrator: the DC blocker m_k = mu m_(k-1) + (1 - mu) a_k (mu from
    ``law_bias_time_s``), then the leaky integrator on a_k - m_k; without a blocker :func:`update_heave`."""
    mu = cal.law_bias_factor
    if mu >= 1.0:
        return update_heave(state, accel_z_mps2, cal)
    mean = mu * state.accel_mean_mps2 + (1.0 - mu) * accel_z_mps2
    return HeaveState(cal.heave_leak_factor * state.velocity_mps + (accel_z_mps2 - mean) * cal.cycle_s, mean)


def corner_values(heave: float, roll: float, pitch: float, cal: EcuCalibration) -> list[float]:
    """``heave + y_i roll - x_i pitch`` at FL, FR, RL, RR, on Python floats.

    The ECU's cycle uses floats because four corners cost less so than as 4-element array calls; the same
    formula gives the body acceleration (heave acceleration, roll and pitch accelerations).
    """
    return [heave + y * roll - x * pitch for x, y in zip(cal.corner_x_m, cal.corner_y_m, strict=True)]


def corner_body_velocity(heave_mps: float, roll_rate: float, pitch_rate: float, cal: EcuCalibration) -> np.ndarray:
    """Body vertical velocity above FL, FR, RL, RR [m/s], as an array."""
    return np.array(corner_values(heave_mps, roll_rate, pitch_rate, cal))
