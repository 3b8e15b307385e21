"""Index layout shared by the numba kernel and its Python wrapper.

The kernel works on flat float64 arrays (fast, and numba treats these module
constants as compile-time integers); this module is the one place that says
which slot holds what, so no other file restates an index.

State vector ``x`` (37 entries), SI units, ISO 8855 axes (x forward, y left,
z up), corners in the order FL, FR, RL, RR:

====  ===========================================================  ========
idx   state                                                        unit
====  ===========================================================  ========
0-2   X, Y (CoG position on the road), psi (yaw angle)             m, rad
3-5   u, v (body-frame longitudinal / lateral velocity), r (yaw)   m/s
6-7   z, w: sprung heave from ride height and its rate             m, m/s
8-9   phi, p: roll angle (left side up positive) and rate          rad
10-11 theta, q: pitch angle (nose down positive) and rate          rad
12-15 zu_i: unsprung vertical displacement from ride height        m
16-19 zu_dot_i                                                     m/s
20-23 omega_i: wheel spin rate                                     rad/s
24-27 rho_x_i: longitudinal tyre deflection (relaxation model)     m
28-31 rho_y_i: lateral tyre deflection (relaxation model)          m
32-35 I_i: damper valve current (after the valve lag)              A
36    integral of the driver's speed error                         m
====  ===========================================================  ========
"""

from __future__ import annotations

from dbc.vocabulary import CORNERS

# ---- state ----
S_X, S_Y, S_PSI, S_U, S_V, S_R = 0, 1, 2, 3, 4, 5
S_Z, S_W, S_PHI, S_P, S_TH, S_Q = 6, 7, 8, 9, 10, 11
S_ZU, S_ZUD, S_OM, S_RX, S_RY, S_I = 12, 16, 20, 24, 28, 32
S_INT = 36
N_STATE = 37

# ---- scalar parameters P[...] ----
(P_G, P_M, P_MS, P_IXX, P_IYY, P_IZZ, P_HS, P_R0, P_IW, P_KT, P_CT, P_MU,
 P_BX, P_CX, P_BY, P_CY, P_SIGX, P_SIGY, P_FRR, P_DRAG, P_IMIN, P_IMAX, P_GAMMA,
 P_VKNEE, P_KNEE_RATIO, P_COMP_RATIO, P_LAG, P_BUMP, P_REBOUND, P_KBS, P_KBS3,
 P_STEER_RATIO, P_DRIVE_FRONT, P_KP, P_KI, P_PASSIVE, P_VTARGET, P_DRIVE_ON, P_AFF) = range(39)
N_PARAM = 39  # P_AFF: the driver's target acceleration (speed profiles), feed-forward; 0 at constant speed

# ---- per-corner parameters C[row, corner] ----
(C_XS, C_XV, C_Y, C_MU, C_KS, C_CPASS, C_FPRE, C_DEFL0, C_SOFT, C_HARD) = range(10)
N_CPARAM = 10

# ---- auxiliary outputs of one derivative evaluation A[...] ----
A_AX, A_AY, A_AZ = 0, 1, 2
A_FZ, A_FD, A_FS, A_H, A_CONTACT, A_ZS, A_ZSD, A_DEFL = 3, 7, 11, 15, 19, 23, 27, 31
A_DELTA_F = 35
N_AUX = 36

# ---- output channels (one row per output sample) ----
SENSOR_CHANNELS = (
    "steer_wheel_angle", "steer_wheel_rate", "accel_x", "accel_y", "accel_z",
    "roll_angle", "roll_rate", "pitch_angle", "pitch_rate", "yaw_angle", "yaw_rate",
    "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr",
    "wheel_steer_angle_fl", "wheel_steer_angle_fr", "vehicle_speed",
)
TRUTH_CHANNELS = (
    *(f"zu_dot_{c}" for c in CORNERS), *(f"zs_dot_{c}" for c in CORNERS),
    *(f"susp_travel_{c}" for c in CORNERS), *(f"tyre_force_{c}" for c in CORNERS),
    "az_cog",
    *(f"damper_current_{c}" for c in CORNERS), *(f"damper_force_{c}" for c in CORNERS),
    *(f"zu_{c}" for c in CORNERS), *(f"road_height_{c}" for c in CORNERS),
    *(f"tyre_contact_{c}" for c in CORNERS),
    "position_x", "position_y",
)
CHANNELS = SENSOR_CHANNELS + TRUTH_CHANNELS
CH = {name: i for i, name in enumerate(CHANNELS)}
N_CHANNEL = len(CHANNELS)

# Channels a real sensor averages over its output period (IMU filter, tooth counting);
# the kernel reads these as a contiguous block starting at accel_x.
CH_AVG_FIRST = CH["accel_x"]
CH_AVG_LAST = CH["wheel_speed_rr"]

#: Units of the channels the bus does not carry; a channel the DBC carries has the DBC's unit
#: (:func:`plant.sim_result.channel_unit`), so no unit is written twice.
UNITS = {
    "position_x": "m", "position_y": "m", "time": "s",
    "wheel_steer_angle_fl": "rad", "wheel_steer_angle_fr": "rad",
}
for _c in CORNERS:
    UNITS.update({
        f"zs_dot_{_c}": "m/s", f"susp_travel_{_c}": "m", f"tyre_force_{_c}": "N", f"damper_current_{_c}": "A",
        f"damper_force_{_c}": "N", f"zu_{_c}": "m",
        f"road_height_{_c}": "m",
    })
