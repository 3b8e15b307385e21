"""The linearised vertical model, derived by hand, independent of the kernel.

At standstill on a flat road the planar motion, the wheel spins and the tyre
slips are at rest, and the vertical dynamics are seven coupled masses: body
heave z, roll phi, pitch theta and four unsprung displacements zu_i, with

    M q'' + C q' + K q = 0,   q = (z, phi, theta, zu_fl, zu_fr, zu_rl, zu_rr)

The body point above corner i is zs_i = T_i q_b with T_i = (1, y_i, -xs_i).
K holds the springs and tyres plus the gravity term of a body whose CoG sits h_s
above the roll and pitch axes (-m_s g h_s on the roll and pitch diagonal). The
kernel must reproduce these modes from its free response (tests), and the
documented mode frequencies (README) come from here.

Also here: the quarter-car transfer function from road to body displacement and
the mechanical energy the undamped model conserves.
"""

from __future__ import annotations

import numpy as np

from plant import layout as L
from plant.vehicle_params import G_MPS2, VehicleParams


def _corner_geometry(vp: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    a_s, b_s = vp.sprung_cog_to_front_m, vp.sprung_cog_to_rear_m
    xs = np.array([a_s, a_s, -b_s, -b_s])
    y = np.array([vp.track_front_m, -vp.track_front_m, vp.track_rear_m, -vp.track_rear_m]) / 2.0
    return xs, y


def vertical_matrices(vp: VehicleParams, passive: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness matrices (7x7) of the vertical model (passive damping)."""
    xs, y = _corner_geometry(vp)
    ks = np.array([vp.spring_front_npm] * 2 + [vp.spring_rear_npm] * 2)
    cs = np.array([vp.damping_front_nspm] * 2 + [vp.damping_rear_nspm] * 2) if passive else np.zeros(4)
    mu = np.array([vp.unsprung_front_kg] * 2 + [vp.unsprung_rear_kg] * 2)
    kt, ct = vp.tyre_stiffness_npm, vp.tyre_damping_nspm
    M = np.diag([vp.sprung_mass_kg, vp.roll_inertia_kgm2, vp.pitch_inertia_kgm2, *mu])
    K = np.zeros((7, 7))
    C = np.zeros((7, 7))
    for i in range(4):
        T = np.array([1.0, y[i], -xs[i]])
        for mat, coef, coef_t in ((K, ks[i], kt), (C, cs[i], ct)):
            mat[:3, :3] += coef * np.outer(T, T)
            mat[:3, 3 + i] -= coef * T
            mat[3 + i, :3] -= coef * T
            mat[3 + i, 3 + i] += coef + coef_t
    pendulum = vp.sprung_mass_kg * G_MPS2 * vp.cog_height_m
    K[1, 1] -= pendulum
    K[2, 2] -= pendulum
    return M, C, K


def state_matrix(vp: VehicleParams) -> np.ndarray:
    """First-order system matrix A (14x14) for (q, q')."""
    M, C, K = vertical_matrices(vp)
    Minv = np.linalg.inv(M)
    A = np.zeros((14, 14))
    A[:7, 7:] = np.eye(7)
    A[7:, :7] = -Minv @ K
    A[7:, 7:] = -Minv @ C
    return A


def settled_on(vp: VehicleParams, road_heights_m: np.ndarray) -> np.ndarray:
    """Static equilibrium q = (z, phi, theta, zu_fl .. zu_rr) on road heights h_i under the tyres [m].

    ``K q = f`` with the tyre springs pushing each wheel by ``kt h_i``: the body and the wheels settle
    where springs, tyres and gravity balance, as after a long wait on that road. Zero heights give
    exactly q = 0 (ride height), so a run that starts on flat road is unchanged.
    """
    h = np.asarray(road_heights_m, dtype=np.float64)
    if not np.any(h):
        return np.zeros(7)
    _, _, K = vertical_matrices(vp)
    f = np.zeros(7)
    f[3:] = vp.tyre_stiffness_npm * h
    return np.linalg.solve(K, f)


def modes_from_eigenvalues(eigvals: np.ndarray) -> list[tuple[float, float]]:
    """(natural frequency Hz, damping ratio) of each complex pair, sorted by frequency."""
    out = []
    for lam in eigvals:
        if lam.imag > 1e-9:
            wn = abs(lam)
            out.append((wn / (2 * np.pi), -lam.real / wn))
    return sorted(out)


def quarter_car_transmissibility(freq_hz: np.ndarray, sprung_kg: float, unsprung_kg: float, spring_npm: float,
                                 damping_nspm: float, tyre_npm: float, tyre_damping_nspm: float) -> np.ndarray:
    """Complex transfer function road displacement -> body displacement of a quarter car."""
    s = 2j * np.pi * np.asarray(freq_hz, dtype=np.float64)
    ks = spring_npm + damping_nspm * s
    kt = tyre_npm + tyre_damping_nspm * s
    # [ms s^2 + ks, -ks; -ks, mu s^2 + ks + kt] [zs; zu] = [0; kt zr]
    a11 = sprung_kg * s**2 + ks
    a22 = unsprung_kg * s**2 + ks + kt
    det = a11 * a22 - ks * ks
    return ks * kt / det


def mechanical_energy_j(state: np.ndarray, vp: VehicleParams) -> float:
    """Energy of the vertical subsystem at standstill on a flat road [J], up to a constant.

    Kinetic energy of body and wheels plus spring, tyre and gravity potentials,
    consistent with the kernel's preloaded springs and small-angle kinematics.
    Conserved exactly by the undamped model (no bump stop or lift-off reached).
    """
    xs, y = _corner_geometry(vp)
    ks = np.array([vp.spring_front_npm] * 2 + [vp.spring_rear_npm] * 2)
    mu = np.array([vp.unsprung_front_kg] * 2 + [vp.unsprung_rear_kg] * 2)
    pre = np.asarray(vp.static_spring_loads_n())
    tyre0 = np.asarray(vp.static_tyre_loads_n())
    z, w, phi, p, th, q = (state[k] for k in (L.S_Z, L.S_W, L.S_PHI, L.S_P, L.S_TH, L.S_Q))
    zu = state[L.S_ZU:L.S_ZU + 4]
    zud = state[L.S_ZUD:L.S_ZUD + 4]
    ms = vp.sprung_mass_kg
    kinetic = 0.5 * (ms * w**2 + vp.roll_inertia_kgm2 * p**2 + vp.pitch_inertia_kgm2 * q**2 + np.sum(mu * zud**2))
    kinetic += 0.5 * vp.mass_kg * (state[L.S_U] ** 2 + state[L.S_V] ** 2)
    kinetic += 0.5 * vp.yaw_inertia_kgm2 * state[L.S_R] ** 2
    kinetic += 0.5 * vp.wheel_inertia_kgm2 * np.sum(state[L.S_OM:L.S_OM + 4] ** 2)
    d = zu - (z + y * phi - xs * th)
    springs = np.sum(pre * d + 0.5 * ks * d**2)
    tyres = np.sum(0.5 * vp.tyre_stiffness_npm * zu**2 - tyre0 * zu)
    gravity = G_MPS2 * (ms * z + np.sum(mu * zu)) - 0.5 * ms * G_MPS2 * vp.cog_height_m * (phi**2 + th**2)
    return float(kinetic + springs + tyres + gravity)
