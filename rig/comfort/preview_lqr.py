"""Clipped-optimal control with full state and road preview: the design half of the semi-active bound.

Why this design: the bound must say what a semi-active damper could do on a scenario if the
controller knew everything, so every controller's gain can be read as a fraction of what is
achievable. The standard construction (Tseng & Hedrick 1994 "clipped optimal"; preview as in
Hac 1992 and Tomizuka 1976) is an LQ regulator for ideal active forces on the linear seven-mass
model (:mod:`plant.linear_model`), with the road heights under the four tyres for the next
``preview_s`` seconds in its state, whose forces are then clipped to what the damper can give:
a dissipative force between its soft and hard ends at the corner's present velocity.

State (deviations from the settled car): q = (heave, roll, pitch, zu_fl..zu_rr) and q', then the
road heights r_0 .. r_N of the four corners at this and the next N control periods (the last is
followed by zeros: nothing beyond the horizon is known). Cost per period:
az^2 + w_tyre * sum (zu - r_0)^2 + w_travel * sum (zu - zs)^2 + w_force * sum u^2, with az the
CoG's heave acceleration, which the forces enter directly (the cross term of the Riccati equation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from plant.linear_model import vertical_matrices
from plant.vehicle_params import VehicleParams


@dataclass(frozen=True)
class PreviewWeights:
    """Weights of the LQ cost, relative to the CoG heave acceleration's (1 per (m/s^2)^2)."""

    tyre_per_m2: float = 1.0e4
    travel_per_m2: float = 1.0e3
    force_per_n2: float = 1.0e-7
    preview_s: float = 0.3


def corner_rows(vp: VehicleParams) -> np.ndarray:
    """T (4x3): body point above corner i = T_i . (heave, roll, pitch), as the kernel's zs_i."""
    xs = np.array([vp.sprung_cog_to_front_m] * 2 + [-vp.sprung_cog_to_rear_m] * 2)
    y = np.array([vp.track_front_m, -vp.track_front_m, vp.track_rear_m, -vp.track_rear_m]) / 2.0
    return np.column_stack([np.ones(4), y, -xs])


def _continuous(vp: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """x' = A x + Bu u + Br r for x = (q, q'): damper forces u (positive pushes the body up) and road r."""
    M, C, K = vertical_matrices(vp, passive=False)
    T = corner_rows(vp)
    Su = np.zeros((7, 4))
    Su[:3, :] = T.T
    Su[3:, :] = -np.eye(4)
    Sr = np.zeros((7, 4))
    Sr[3:, :] = vp.tyre_stiffness_npm * np.eye(4)  # the tyre damping's road term ct r' is left out: ~2 % of kt
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((7, 7)), np.eye(7)], [-Minv @ K, -Minv @ C]])
    Bu = np.vstack([np.zeros((7, 4)), Minv @ Su])
    Br = np.vstack([np.zeros((7, 4)), Minv @ Sr])
    return A, Bu, Br, T


def _zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    n, m = A.shape[0], B.shape[1]
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    return E[:n, :n], E[:n, n:]


def preview_gain(vp: VehicleParams, weights: PreviewWeights, dt_s: float) -> tuple[np.ndarray, int]:
    """The LQ gain K (4 x (14 + 4 (N + 1))) with u = -K x_aug, and the preview length N [periods]."""
    A, Bu, Br, T = _continuous(vp)
    n_prev = max(round(weights.preview_s / dt_s), 0)
    Ad, Bd = _zoh(A, np.hstack([Bu, Br]), dt_s)
    Bud, Brd = Bd[:, :4], Bd[:, 4:]
    nr = 4 * (n_prev + 1)
    n = 14 + nr
    Aa = np.zeros((n, n))
    Aa[:14, :14] = Ad
    Aa[:14, 14:18] = Brd
    for j in range(n_prev):  # r_j <- r_{j+1}
        Aa[14 + 4 * j:18 + 4 * j, 18 + 4 * j:22 + 4 * j] = np.eye(4)
    Ba = np.vstack([Bud, np.zeros((nr, 4))])
    # outputs: az (row of q''), tyre deflections zu - r_0, travels zu - T q_b
    Cy = np.zeros((9, n))
    Dy = np.zeros((9, 4))
    Cy[0, :14] = A[7, :]
    Cy[0, 14:18] = Br[7, :]
    Dy[0, :] = Bu[7, :]
    Cy[1:5, 3:7] = np.eye(4)
    Cy[1:5, 14:18] = -np.eye(4)
    Cy[5:9, 3:7] = np.eye(4)
    Cy[5:9, 0:3] = -T
    W = np.diag([1.0] + [weights.tyre_per_m2] * 4 + [weights.travel_per_m2] * 4)
    Q = Cy.T @ W @ Cy
    N = Cy.T @ W @ Dy
    R = Dy.T @ W @ Dy + weights.force_per_n2 * np.eye(4)
    P = scipy.linalg.solve_discrete_are(Aa, Ba, Q, R, s=N)
    K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa + N.T)
    return K, n_prev


def body_states(zu: np.ndarray, travel: np.ndarray, zu_dot: np.ndarray, zs_dot: np.ndarray,
                T: np.ndarray) -> np.ndarray:
    """(q, q') of the linear model from the corner truths (travel = zu - zs, as the kernel's)."""
    pinv = np.linalg.pinv(T)
    qb = pinv @ (zu - travel)
    qb_dot = pinv @ zs_dot
    return np.concatenate([qb, zu, qb_dot, zu_dot])


def clip_to_damper(force_n: np.ndarray, compression_mps: np.ndarray, soft: np.ndarray, hard: np.ndarray,
                   knee_mps: float, knee_ratio: float) -> np.ndarray:
    """The low-speed coefficient [N s/m] whose force is nearest the desired one at this velocity.

    A damper only dissipates: where the desired force and the velocity differ in sign the best it
    can do is its softest setting."""
    av = np.abs(compression_mps)
    g = np.where(av <= knee_mps, av, knee_mps + knee_ratio * (av - knee_mps)) * np.sign(compression_mps)
    same = force_n * g > 0.0
    wanted = np.where(same, force_n / np.where(same, g, 1.0), soft)
    return np.clip(wanted, soft, hard)
