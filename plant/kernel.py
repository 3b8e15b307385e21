"""Equations of motion of the 14-DOF vehicle and their fixed-step RK4 integration (numba).

Degrees of freedom: body longitudinal, lateral and yaw (planar, body frame);
body heave, roll and pitch (small angles, about the sprung-mass CoG); four
unsprung vertical; four wheel spins. Extra first-order states: the tyres'
longitudinal and lateral deflections (relaxation-length transient slip), the
damper valve currents and the driver's speed integral. Index layout:
:mod:`plant.layout`.

Per corner i (position xs_i from the sprung CoG, xv_i from the vehicle CoG,
y_i lateral; y left positive):

    zs_i   = z + y_i phi - xs_i theta                       body point above the wheel
    d_i    = zu_i - zs_i                                    suspension compression
    Fs_i   = Fpre_i + k_i d_i + stop(d_i) + Fd(d_i', I_i)   force on the body, up
    delta  = delta0_i + h_i - zu_i                          tyre deflection (h: effective road)
    Fz_i   = max(0, kt delta + ct delta')  if delta > 0     no pulling force: lift-off
    Re_i   = r0 - delta / 3                                 rolling radius shrinks with load
    vt_i   = vwx cos(beta) + zu_i' sin(beta)                wheel-centre speed along the effective
                                                            road (slope tan(beta)): how vertical
                                                            wheel motion reaches wheel speed
    rho_x' = -(vt_i - omega_i Re_i) - |vwx| rho_x / sigma_x     kappa = rho_x / sigma_x
    rho_y' = -vwy - |vwx| rho_y / sigma_y                        alpha = rho_y / sigma_y
    Fx_i   = mu Fz sin(Cx atan(Bx kappa)),  Fy_i = mu Fz sin(Cy atan(By alpha))
    Iw omega_i' = T_drive_i - Fx_i Re_i - f_rr Fz_i Re_i tanh(omega_i / 0.5)
    m_u zu_i''  = Fz_i - Fs_i - m_u g

Horizontal force on the body from each tyre: (Fx, Fy) rotated by the steer
angle, plus the road-slope component of the normal force -Fz grad(h). Then

    m (u' - v r) = sum Fbx - drag u|u|,   m (v' + u r) = sum Fby,   Izz r' = sum (xv Fby - y Fbx)
    m_s z''      = sum Fs - m_s g
    Ixx phi''    = sum y_i Fs_i + m_s h_s a_y + m_s g h_s phi     (load transfer couples handling
    Iyy theta''  = -sum xs_i Fs_i - m_s h_s a_x + m_s g h_s theta  into ride)

with a_x = u' - v r and a_y = v' + u r. The horizontal tyre forces act on the body
at ground level (roll and pitch axes at the ground), and the wheel centres move
horizontally with the body's planar motion.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from plant.damper import damper_force
from plant.layout import (
    A_AX,
    A_AY,
    A_AZ,
    A_CONTACT,
    A_DEFL,
    A_DELTA_F,
    A_FD,
    A_FS,
    A_FZ,
    A_H,
    A_ZS,
    A_ZSD,
    C_CPASS,
    C_DEFL0,
    C_FPRE,
    C_HARD,
    C_KS,
    C_MU,
    C_SOFT,
    C_XS,
    C_XV,
    C_Y,
    CH,
    CH_AVG_FIRST,
    CH_AVG_LAST,
    N_AUX,
    N_CHANNEL,
    N_STATE,
    P_AFF,
    P_BUMP,
    P_BX,
    P_BY,
    P_COMP_RATIO,
    P_CT,
    P_CX,
    P_CY,
    P_DRAG,
    P_DRIVE_FRONT,
    P_DRIVE_ON,
    P_FRR,
    P_G,
    P_GAMMA,
    P_HS,
    P_IMAX,
    P_IMIN,
    P_IW,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_KBS,
    P_KBS3,
    P_KI,
    P_KNEE_RATIO,
    P_KP,
    P_KT,
    P_LAG,
    P_M,
    P_MS,
    P_MU,
    P_PASSIVE,
    P_R0,
    P_REBOUND,
    P_SIGX,
    P_SIGY,
    P_STEER_RATIO,
    P_VKNEE,
    P_VTARGET,
    S_I,
    S_INT,
    S_OM,
    S_P,
    S_PHI,
    S_PSI,
    S_Q,
    S_R,
    S_RX,
    S_RY,
    S_TH,
    S_U,
    S_V,
    S_W,
    S_X,
    S_Y,
    S_Z,
    S_ZU,
    S_ZUD,
)

ROAD_GRID = 0
ROAD_POSTS = 1

# output-channel columns as plain ints (numba reads module-level ints as constants)
_O_ACCEL_X = CH["accel_x"]
_O_ACCEL_Y = CH["accel_y"]
_O_ACCEL_Z = CH["accel_z"]
_O_AZ_COG = CH["az_cog"]
_O_DAMPER_CURRENT_FL = CH["damper_current_fl"]
_O_DAMPER_FORCE_FL = CH["damper_force_fl"]
_O_PITCH_ANGLE = CH["pitch_angle"]
_O_PITCH_RATE = CH["pitch_rate"]
_O_POSITION_X = CH["position_x"]
_O_POSITION_Y = CH["position_y"]
_O_ROAD_HEIGHT_FL = CH["road_height_fl"]
_O_ROLL_ANGLE = CH["roll_angle"]
_O_ROLL_RATE = CH["roll_rate"]
_O_STEER_WHEEL_ANGLE = CH["steer_wheel_angle"]
_O_STEER_WHEEL_RATE = CH["steer_wheel_rate"]
_O_SUSP_TRAVEL_FL = CH["susp_travel_fl"]
_O_TYRE_CONTACT_FL = CH["tyre_contact_fl"]
_O_TYRE_FORCE_FL = CH["tyre_force_fl"]
_O_VEHICLE_SPEED = CH["vehicle_speed"]
_O_WHEEL_SPEED_FL = CH["wheel_speed_fl"]
_O_WHEEL_STEER_ANGLE_FL = CH["wheel_steer_angle_fl"]
_O_WHEEL_STEER_ANGLE_FR = CH["wheel_steer_angle_fr"]
_O_YAW_ANGLE = CH["yaw_angle"]
_O_YAW_RATE = CH["yaw_rate"]
_O_ZS_DOT_FL = CH["zs_dot_fl"]
_O_ZU_DOT_FL = CH["zu_dot_fl"]
_O_ZU_FL = CH["zu_fl"]


@numba.njit(cache=True, inline="always")
def _road_lookup(zg, sg, geo, xq, yq):
    """Bilinear effective height h, its x slope (tandem cam) and its y slope at (xq, yq).

    ``geo`` = (x0, dx, y0, dy, wrap_start, wrap_length, row0); a positive wrap_length maps x
    beyond wrap_start + wrap_length back into that lap (endless real-time runs); ``zg`` holds rows
    row0 .. of the road (a window of a long road, :mod:`plant.road_window`).
    """
    x0, dx, y0, dy = geo[0], geo[1], geo[2], geo[3]
    nx, ny = zg.shape
    if geo[5] > 0.0 and xq > geo[4] + geo[5]:  # endless run: drive the road's profile again, lap after lap
        xq = geo[4] + (xq - geo[4]) % geo[5]
    fx = (xq - x0) / dx - geo[6]  # geo[6]: the first row of a windowed grid (an integer; 0 for a whole road)
    fy = (yq - y0) / dy
    if not fx >= 0.0:  # also NaN: a diverged state must not index outside the grid (the simulator reports it)
        fx = 0.0
    elif fx > nx - 1.000001:
        fx = nx - 1.000001
    if not fy >= 0.0:
        fy = 0.0
    elif fy > ny - 1.000001:
        fy = ny - 1.000001
    ix = int(fx)
    iy = int(fy)
    tx = fx - ix
    ty = fy - iy
    z00 = zg[ix, iy]
    z10 = zg[ix + 1, iy]
    z01 = zg[ix, iy + 1]
    z11 = zg[ix + 1, iy + 1]
    h = (z00 * (1 - tx) + z10 * tx) * (1 - ty) + (z01 * (1 - tx) + z11 * tx) * ty
    sx = (sg[ix, iy] * (1 - tx) + sg[ix + 1, iy] * tx) * (1 - ty) + (sg[ix, iy + 1] * (1 - tx)
                                                                       + sg[ix + 1, iy + 1] * tx) * ty
    sy = ((z01 - z00) * (1 - tx) + (z11 - z10) * tx) / dy
    return h, sx, sy


@numba.njit(cache=True)
def derivative(x, dx_out, aux, P, C, zg, sg, geo, road_mode, post_h, post_hd, steer_sw, icmd):
    """Time derivative of the state ``x`` into ``dx_out``; forces and accelerations into ``aux``.

    ``post_h`` / ``post_hd`` (road heights and rates under each tyre) are used when
    ``road_mode`` is ROAD_POSTS (a four-post rig); otherwise the grid road is read.
    """
    g = P[P_G]
    psi = x[S_PSI]
    u = x[S_U]
    v = x[S_V]
    r = x[S_R]
    phi = x[S_PHI]
    th = x[S_TH]
    cpsi = math.cos(psi)
    spsi = math.sin(psi)
    delta_f = steer_sw / P[P_STEER_RATIO]
    cdf = math.cos(delta_f)
    sdf = math.sin(delta_f)
    avx_body = abs(u)
    # driver: PI on speed plus feed-forward of the target acceleration (speed profiles; 0 at constant
    # speed), rolling resistance and drag (zero at standstill)
    t_total = 0.0
    if P[P_DRIVE_ON] > 0.0:
        e = P[P_VTARGET] - u
        f_ff = P[P_FRR] * P[P_M] * g * math.tanh(u / 0.5) + P[P_DRAG] * u * abs(u)
        t_total = (P[P_M] * (P[P_KP] * e + P[P_KI] * x[S_INT] + P[P_AFF]) + f_ff) * P[P_R0]
    sum_fbx = 0.0
    sum_fby = 0.0
    mz = 0.0
    sum_fs = 0.0
    roll_m = 0.0
    pitch_m = 0.0
    for i in range(4):
        xs = C[C_XS, i]
        xv = C[C_XV, i]
        y = C[C_Y, i]
        zs_i = x[S_Z] + y * phi - xs * th
        zsd_i = x[S_W] + y * x[S_P] - xs * x[S_Q]
        zu = x[S_ZU + i]
        zud = x[S_ZUD + i]
        d = zu - zs_i
        dd = zud - zsd_i
        fs = C[C_FPRE, i] + C[C_KS, i] * d
        if d > P[P_BUMP]:
            e = d - P[P_BUMP]
            fs += P[P_KBS] * e + P[P_KBS3] * e * e * e
        elif d < -P[P_REBOUND]:
            e = -P[P_REBOUND] - d
            fs -= P[P_KBS] * e + P[P_KBS3] * e * e * e
        if P[P_PASSIVE] > 0.0:
            fd = C[C_CPASS, i] * dd
        else:
            fd = damper_force(dd, x[S_I + i], C[C_SOFT, i], C[C_HARD, i], P[P_IMIN], P[P_IMAX], P[P_GAMMA],
                              P[P_VKNEE], P[P_KNEE_RATIO], P[P_COMP_RATIO])
        fsusp = fs + fd
        # corner velocities in the body frame and on the road
        vbx = u - r * y
        vby = v + r * xv
        if road_mode == ROAD_POSTS:
            h = post_h[i]
            hd = post_hd[i]
            sx = 0.0
            sy = 0.0
        else:
            xi = x[S_X] + xv * cpsi - y * spsi
            yi = x[S_Y] + xv * spsi + y * cpsi
            h, sx, sy = _road_lookup(zg, sg, geo, xi, yi)
            hd = sx * (vbx * cpsi - vby * spsi) + sy * (vbx * spsi + vby * cpsi)
        defl = C[C_DEFL0, i] + h - zu
        fz = 0.0
        contact = 0.0
        if defl > 0.0:
            contact = 1.0
            fz = P[P_KT] * defl + P[P_CT] * (hd - zud)
            if fz < 0.0:
                fz = 0.0
        else:
            defl = 0.0
        # wheel frame (front wheels steer)
        if i < 2:
            cd = cdf
            sd = sdf
        else:
            cd = 1.0
            sd = 0.0
        vwx = vbx * cd + vby * sd
        vwy = -vbx * sd + vby * cd
        # effective-road slope along the wheel heading (heading psi + delta)
        s_w = sx * (cpsi * cd - spsi * sd) + sy * (spsi * cd + cpsi * sd)
        cb = 1.0 / math.sqrt(1.0 + s_w * s_w)
        vt = vwx * cb + zud * s_w * cb
        re = P[P_R0] - defl / 3.0
        om = x[S_OM + i]
        vsx = vt - om * re
        avx = abs(vwx)
        rx = x[S_RX + i]
        ry = x[S_RY + i]
        dx_out[S_RX + i] = -vsx - avx * rx / P[P_SIGX]
        dx_out[S_RY + i] = -vwy - avx * ry / P[P_SIGY]
        dmax = P[P_MU] * fz
        fx = dmax * math.sin(P[P_CX] * math.atan(P[P_BX] * rx / P[P_SIGX]))
        fy = dmax * math.sin(P[P_CY] * math.atan(P[P_BY] * ry / P[P_SIGY]))
        share = P[P_DRIVE_FRONT] * 0.5 if i < 2 else (1.0 - P[P_DRIVE_FRONT]) * 0.5
        t_rr = P[P_FRR] * fz * re * math.tanh(om / 0.5)
        dx_out[S_OM + i] = (share * t_total - fx * re - t_rr) / P[P_IW]
        # horizontal forces on the body: tyre forces plus the slope part of the normal force
        fbx = fx * cd - fy * sd - fz * (sx * cpsi + sy * spsi)
        fby = fx * sd + fy * cd - fz * (-sx * spsi + sy * cpsi)
        sum_fbx += fbx
        sum_fby += fby
        mz += xv * fby - y * fbx
        sum_fs += fsusp
        roll_m += y * fsusp
        pitch_m -= xs * fsusp
        dx_out[S_ZU + i] = zud
        dx_out[S_ZUD + i] = (fz - fsusp - C[C_MU, i] * g) / C[C_MU, i]
        dx_out[S_I + i] = (icmd[i] - x[S_I + i]) / P[P_LAG]
        aux[A_FZ + i] = fz
        aux[A_FD + i] = fd
        aux[A_FS + i] = fsusp
        aux[A_H + i] = h
        aux[A_CONTACT + i] = contact
        aux[A_ZS + i] = zs_i
        aux[A_ZSD + i] = zsd_i
        aux[A_DEFL + i] = d
    m = P[P_M]
    ms = P[P_MS]
    hs = P[P_HS]
    ax = (sum_fbx - P[P_DRAG] * u * avx_body) / m
    ay = sum_fby / m
    dx_out[S_X] = u * cpsi - v * spsi
    dx_out[S_Y] = u * spsi + v * cpsi
    dx_out[S_PSI] = r
    dx_out[S_U] = ax + v * r
    dx_out[S_V] = ay - u * r
    dx_out[S_R] = mz / P[P_IZZ]
    dx_out[S_Z] = x[S_W]
    dx_out[S_W] = sum_fs / ms - g
    dx_out[S_PHI] = x[S_P]
    dx_out[S_P] = (roll_m + ms * hs * ay + ms * g * hs * phi) / P[P_IXX]
    dx_out[S_TH] = x[S_Q]
    dx_out[S_Q] = (pitch_m - ms * hs * ax + ms * g * hs * th) / P[P_IYY]
    dx_out[S_INT] = P[P_VTARGET] - u if P[P_DRIVE_ON] > 0.0 else 0.0
    aux[A_AX] = ax
    aux[A_AY] = ay
    aux[A_AZ] = dx_out[S_W]
    aux[A_DELTA_F] = delta_f


@numba.njit(cache=True)
def _record(out_row, x, aux, steer, steer_rate, acc, n_acc):
    """Fill one output row: averaged sensors from ``acc``, instantaneous truth from ``aux``."""
    out_row[_O_STEER_WHEEL_ANGLE] = steer
    out_row[_O_STEER_WHEEL_RATE] = steer_rate
    for k in range(CH_AVG_FIRST, CH_AVG_LAST + 1):
        out_row[k] = acc[k] / n_acc
    out_row[_O_WHEEL_STEER_ANGLE_FL] = aux[A_DELTA_F]
    out_row[_O_WHEEL_STEER_ANGLE_FR] = aux[A_DELTA_F]
    out_row[_O_VEHICLE_SPEED] = x[S_U]
    for i in range(4):
        out_row[_O_ZU_DOT_FL + i] = x[S_ZUD + i]
        out_row[_O_ZS_DOT_FL + i] = aux[A_ZSD + i]
        out_row[_O_SUSP_TRAVEL_FL + i] = aux[A_DEFL + i]
        out_row[_O_TYRE_FORCE_FL + i] = aux[A_FZ + i]
        out_row[_O_DAMPER_CURRENT_FL + i] = x[S_I + i]
        out_row[_O_DAMPER_FORCE_FL + i] = aux[A_FD + i]
        out_row[_O_ZU_FL + i] = x[S_ZU + i]
        out_row[_O_ROAD_HEIGHT_FL + i] = aux[A_H + i]
        out_row[_O_TYRE_CONTACT_FL + i] = aux[A_CONTACT + i]
    out_row[_O_AZ_COG] = aux[A_AZ]
    out_row[_O_POSITION_X] = x[S_X]
    out_row[_O_POSITION_Y] = x[S_Y]


@numba.njit(cache=True)
def _accumulate(acc, x, aux, P):
    """Add one internal sample of the averaged sensor channels (IMU and wheel speeds)."""
    g = P[P_G]
    acc[_O_ACCEL_X] += aux[A_AX] - g * x[S_TH]
    acc[_O_ACCEL_Y] += aux[A_AY] + g * x[S_PHI]
    acc[_O_ACCEL_Z] += aux[A_AZ]
    acc[_O_ROLL_ANGLE] += x[S_PHI]
    acc[_O_ROLL_RATE] += x[S_P]
    acc[_O_PITCH_ANGLE] += x[S_TH]
    acc[_O_PITCH_RATE] += x[S_Q]
    acc[_O_YAW_ANGLE] += x[S_PSI]
    acc[_O_YAW_RATE] += x[S_R]
    for i in range(4):
        acc[_O_WHEEL_SPEED_FL + i] += x[S_OM + i]


@numba.njit(cache=True)
def integrate(x, P, C, zg, sg, geo, road_mode, post_h, steer, steer_rate, icmd, h_s, n_sub, out, contact_losses):
    """Advance ``x`` in place by ``out.shape[0]`` output periods of ``n_sub`` RK4 steps each.

    ``steer`` / ``steer_rate``: steering-wheel angle [rad] and rate at every internal
    step boundary (length n_out*n_sub + 1). ``post_h``: road height under each tyre,
    shape (4, same length), read only for the four-post rig (linear between samples).
    ``icmd``: commanded currents, held.
    Each output row holds the sensors averaged over the period and the truth at its
    end. ``contact_losses`` counts, per tyre, transitions from contact to lift-off.
    """
    n_out = out.shape[0]
    k1 = np.empty(N_STATE)
    k2 = np.empty(N_STATE)
    k3 = np.empty(N_STATE)
    k4 = np.empty(N_STATE)
    xt = np.empty(N_STATE)
    aux = np.empty(N_AUX)
    aux_tmp = np.empty(N_AUX)
    acc = np.zeros(N_CHANNEL)
    ph = np.empty(4)
    phd = np.empty(4)
    in_contact = np.ones(4)
    step = 0
    for j in range(n_out):
        acc[:] = 0.0
        for s in range(n_sub):
            for i in range(4):
                ph[i] = post_h[i, step]
                phd[i] = (post_h[i, step + 1] - post_h[i, step]) / h_s
            derivative(x, k1, aux, P, C, zg, sg, geo, road_mode, ph, phd, steer[step], icmd)
            if s > 0:
                _accumulate(acc, x, aux, P)
            for i in range(4):
                if in_contact[i] > 0.0 and aux[A_CONTACT + i] == 0.0:
                    contact_losses[i] += 1
                in_contact[i] = aux[A_CONTACT + i]
            st_mid = 0.5 * (steer[step] + steer[step + 1])
            for i in range(4):
                ph[i] = 0.5 * (post_h[i, step] + post_h[i, step + 1])
            for k in range(N_STATE):
                xt[k] = x[k] + 0.5 * h_s * k1[k]
            derivative(xt, k2, aux_tmp, P, C, zg, sg, geo, road_mode, ph, phd, st_mid, icmd)
            for k in range(N_STATE):
                xt[k] = x[k] + 0.5 * h_s * k2[k]
            derivative(xt, k3, aux_tmp, P, C, zg, sg, geo, road_mode, ph, phd, st_mid, icmd)
            for i in range(4):
                ph[i] = post_h[i, step + 1]
            for k in range(N_STATE):
                xt[k] = x[k] + h_s * k3[k]
            derivative(xt, k4, aux_tmp, P, C, zg, sg, geo, road_mode, ph, phd, steer[step + 1], icmd)
            for k in range(N_STATE):
                x[k] += h_s / 6.0 * (k1[k] + 2.0 * k2[k] + 2.0 * k3[k] + k4[k])
            step += 1
        # the state at the end of the period: last averaged sample and the truth row
        derivative(x, k1, aux, P, C, zg, sg, geo, road_mode, ph, phd, steer[step], icmd)
        _accumulate(acc, x, aux, P)
        _record(out[j], x, aux, steer[step], steer_rate[step], acc, n_sub)
