"""Effective road of an enveloping tyre: the tandem-cam model (Schmeitz; Pacejka ch. 10).

A point-contact tyre follows every step of a cleat exactly, which produces force
spikes no real tyre shows: a tyre swallows short obstacles in its contact patch.
MF-Swift models this with two elliptical cams, a distance ``l_s`` apart, that
slide over the road; the effective height is the mean of the cams' heights and
the effective slope is their difference over ``l_s``. The slope matters twice:
the normal force gets a horizontal component (a cleat brakes the wheel), and the
wheel centre's speed along the effective road includes its vertical velocity,
which is how wheel speed carries information about wheel vertical motion.

Here the cams are circles of the tyre's radius (a_e = b_e = r0, exponent 2) and
``l_s`` is fixed at 0.8 x the contact length at nominal load, both documented in
:class:`~plant.vehicle_params.VehicleParams`. The effective road is computed
once per road on the road's own grid (x direction), so the simulation step only
interpolates.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from plant.roads.grid import RoadGrid


@numba.njit(cache=True)
def _cam_heights(z, dx, half_length, radius):
    """Height of a circular cam's lowest point resting on the road at every grid x, per y column."""
    nx, ny = z.shape
    k_max = int(half_length / dx)
    profile = np.empty(2 * k_max + 1)
    for k in range(-k_max, k_max + 1):
        xi = k * dx
        profile[k + k_max] = radius - math.sqrt(max(radius * radius - xi * xi, 0.0))
    # rows outermost and columns innermost: the grid is row-major, so the inner loop runs along memory
    # (a max is exact whatever the order, so this is the same result as any other loop order)
    cam = np.full_like(z, -1e30)
    for i in range(nx):
        for k in range(-k_max, k_max + 1):
            ii = i + k
            if ii < 0:
                ii = 0
            elif ii >= nx:
                ii = nx - 1
            lift = profile[k + k_max]
            for j in range(ny):
                val = z[ii, j] - lift
                if val > cam[i, j]:
                    cam[i, j] = val
    return cam


#: The cam heights of a block of rows (the windowed effective road computes them tile by tile).
cam_heights = _cam_heights


def _shift(a: np.ndarray, offset_cells: float) -> np.ndarray:
    """a evaluated at index + offset_cells along axis 0 (linear interpolation, edges held)."""
    n = a.shape[0]
    idx = np.clip(np.arange(n) + offset_cells, 0.0, n - 1.0)
    i0 = np.minimum(np.floor(idx).astype(np.int64), n - 2)
    t = (idx - i0)[:, None]
    return a[i0] * (1.0 - t) + a[i0 + 1] * t


def effective_road(road: RoadGrid, cam_half_length_m: float, cam_radius_m: float,
                   cam_spacing_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Effective height [m] and effective x slope [-] on the road's grid (tandem cam).

    A flat road gives zero for both; a long wave passes almost unchanged; a short
    cleat is smoothed over about the contact length and approached on a slope.
    """
    cam = _cam_heights(road.z_m, road.dx_m, cam_half_length_m, cam_radius_m)
    half = 0.5 * cam_spacing_m / road.dx_m
    front = _shift(cam, half)
    rear = _shift(cam, -half)
    height = np.ascontiguousarray(0.5 * (front + rear))
    slope = np.ascontiguousarray((front - rear) / cam_spacing_m)
    return height, slope
