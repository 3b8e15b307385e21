"""Flatten parameters into the arrays the numba kernel reads (see :mod:`plant.layout`)."""

from __future__ import annotations

import numpy as np

from plant import layout as L
from plant.vehicle_params import G_MPS2, VehicleParams


def pack_parameters(vp: VehicleParams, *, passive: bool, target_speed_mps: float, drive_on: bool,
                    kp_per_s: float, ki_per_s2: float) -> tuple[np.ndarray, np.ndarray]:
    """Scalar array ``P`` and per-corner array ``C`` for one run."""
    dm = vp.damper
    P = np.zeros(L.N_PARAM)
    P[L.P_G] = G_MPS2
    P[L.P_M] = vp.mass_kg
    P[L.P_MS] = vp.sprung_mass_kg
    P[L.P_IXX] = vp.roll_inertia_kgm2
    P[L.P_IYY] = vp.pitch_inertia_kgm2
    P[L.P_IZZ] = vp.yaw_inertia_kgm2
    P[L.P_HS] = vp.cog_height_m
    P[L.P_R0] = vp.wheel_radius_m
    P[L.P_IW] = vp.wheel_inertia_kgm2
    P[L.P_KT] = vp.tyre_stiffness_npm
    P[L.P_CT] = vp.tyre_damping_nspm
    P[L.P_MU] = vp.road_friction
    P[L.P_CX] = vp.long_shape_factor
    P[L.P_BX] = vp.long_slip_stiffness_per_load / (vp.road_friction * vp.long_shape_factor)
    P[L.P_CY] = vp.lat_shape_factor
    P[L.P_BY] = vp.cornering_stiffness_per_load / (vp.road_friction * vp.lat_shape_factor)
    P[L.P_SIGX] = vp.long_relaxation_m
    P[L.P_SIGY] = vp.lat_relaxation_m
    P[L.P_FRR] = vp.rolling_resistance
    P[L.P_DRAG] = 0.5 * vp.air_density_kgpm3 * vp.drag_area_m2
    P[L.P_IMIN] = dm.current_min_a
    P[L.P_IMAX] = dm.current_max_a
    P[L.P_GAMMA] = dm.current_exponent
    P[L.P_VKNEE] = dm.knee_velocity_mps
    P[L.P_KNEE_RATIO] = dm.knee_slope_ratio
    P[L.P_COMP_RATIO] = dm.compression_ratio
    P[L.P_LAG] = dm.lag_s
    P[L.P_BUMP] = vp.bump_clearance_m
    P[L.P_REBOUND] = vp.rebound_clearance_m
    P[L.P_KBS] = vp.bump_stop_npm
    P[L.P_KBS3] = vp.bump_stop_cubic_npm3
    P[L.P_STEER_RATIO] = vp.steering_ratio
    P[L.P_DRIVE_FRONT] = vp.drive_split_front
    P[L.P_KP] = kp_per_s
    P[L.P_KI] = ki_per_s2
    P[L.P_PASSIVE] = 1.0 if passive else 0.0
    P[L.P_VTARGET] = target_speed_mps
    P[L.P_DRIVE_ON] = 1.0 if drive_on else 0.0

    C = np.zeros((L.N_CPARAM, 4))
    a_s, b_s = vp.sprung_cog_to_front_m, vp.sprung_cog_to_rear_m
    a, b = vp.cog_to_front_m, vp.cog_to_rear_m
    C[L.C_XS] = (a_s, a_s, -b_s, -b_s)
    C[L.C_XV] = (a, a, -b, -b)
    C[L.C_Y] = (vp.track_front_m / 2, -vp.track_front_m / 2, vp.track_rear_m / 2, -vp.track_rear_m / 2)
    C[L.C_MU] = (vp.unsprung_front_kg, vp.unsprung_front_kg, vp.unsprung_rear_kg, vp.unsprung_rear_kg)
    C[L.C_KS] = (vp.spring_front_npm, vp.spring_front_npm, vp.spring_rear_npm, vp.spring_rear_npm)
    C[L.C_CPASS] = (vp.damping_front_nspm, vp.damping_front_nspm, vp.damping_rear_nspm, vp.damping_rear_nspm)
    C[L.C_FPRE] = vp.static_spring_loads_n()
    C[L.C_DEFL0] = np.asarray(vp.static_tyre_loads_n()) / vp.tyre_stiffness_npm
    C[L.C_SOFT] = (dm.soft_front_nspm, dm.soft_front_nspm, dm.soft_rear_nspm, dm.soft_rear_nspm)
    C[L.C_HARD] = (dm.hard_front_nspm, dm.hard_front_nspm, dm.hard_rear_nspm, dm.hard_rear_nspm)
    return P, C
