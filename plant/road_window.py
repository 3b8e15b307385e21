"""The effective road around the car: a window of rows, moved forward tile by tile as the car drives.

The kernel looks the effective road up by row index; with a window it subtracts the window's first
row (``geo[6]``), an integer, from the same global position, so every lookup is bit for bit the
one on the whole road. The window's rows are computed exactly as :func:`plant.tyre_envelope.
effective_road` computes the whole road's: the cam heights from raw rows with a margin of the cam's
reach, the two cams' shift with the *global* row index (the interpolation weight of a fractional
shift depends on it in the last bit). Moving forward keeps the rows it has and computes one tile
of new rows at a time (1 m: about 1.3 ms on the fatigue road), so a real-time step never waits for a
whole window.
"""

from __future__ import annotations

import math

import numpy as np

from plant.roads.lazy import LazyRoad
from plant.tyre_envelope import cam_heights


def shift_rows(cam: np.ndarray, lo: int, out_lo: int, out_hi: int, offset_cells: float, n_total: int) -> np.ndarray:
    """Rows ``out_lo .. out_hi - 1`` of the whole road's cam heights shifted by ``offset_cells``.

    ``cam`` holds the whole road's rows ``lo .. lo + len(cam) - 1``; the arithmetic is the whole
    road's (``plant.tyre_envelope._shift`` on all ``n_total`` rows), restricted to the rows asked for.
    """
    idx = np.clip(np.arange(out_lo, out_hi) + offset_cells, 0.0, n_total - 1.0)
    i0 = np.minimum(np.floor(idx).astype(np.int64), n_total - 2)
    t = (idx - i0)[:, None]
    return cam[i0 - lo] * (1.0 - t) + cam[i0 + 1 - lo] * t


class RoadWindow:
    """Effective height and slope of ``road`` on a window of ``window_m`` around the car.

    :attr:`height` and :attr:`slope` are C-contiguous views that change when the window moves
    (:meth:`ensure` returns True then); :attr:`start` is the road row of their first row.
    """

    def __init__(self, road: LazyRoad, cam_half_length_m: float, cam_radius_m: float, cam_spacing_m: float,
                 window_m: float = 40.0, tile_m: float = 1.0) -> None:
        self.road = road
        self.cam = (cam_half_length_m, cam_radius_m, cam_spacing_m)
        dx = road.dx_m
        self.half = 0.5 * cam_spacing_m / dx
        self.reach = int(cam_half_length_m / dx) + math.ceil(self.half) + 2  # rows of raw road one row needs
        self.rows_n = min(road.nx, max(round(window_m / dx), 4 * round(tile_m / dx)))
        self.tile = max(1, min(round(tile_m / dx), self.rows_n // 4))
        # the window is a view of a buffer three windows long: moving forward only advances the view and
        # fills the new rows; the rows kept are copied to the front once per two windows driven
        self._buf_h = np.zeros((3 * self.rows_n, road.ny))
        self._buf_s = np.zeros((3 * self.rows_n, road.ny))
        self._p = 0
        self.height = self._buf_h[:self.rows_n]
        self.slope = self._buf_s[:self.rows_n]
        self.start = -1  # first row of the window; -1: not filled yet
        self.tiles_computed = 0

    def compute(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        """Effective height and slope of rows ``a .. b - 1``, as the whole road's computation gives them."""
        n, shift = self.road.nx, math.ceil(self.half) + 1
        c_lo, c_hi = max(0, a - shift), min(n, b + shift)
        r_lo, r_hi = max(0, c_lo - self.reach), min(n, c_hi + self.reach)
        cam = cam_heights(self.road.rows(r_lo, r_hi), self.road.dx_m, self.cam[0], self.cam[1])
        front = shift_rows(cam, r_lo, a, b, self.half, n)
        rear = shift_rows(cam, r_lo, a, b, -self.half, n)
        self.tiles_computed += 1
        return 0.5 * (front + rear), (front - rear) / self.cam[2]

    def ensure(self, row_lo: int, row_hi: int) -> bool:
        """Cover rows ``row_lo .. row_hi`` (clipped to the road); True if the window moved."""
        n, w = self.road.nx, self.rows_n
        row_lo, row_hi = max(0, row_lo), min(n, row_hi)
        if self.start >= 0 and self.start <= row_lo and row_hi <= self.start + w:
            return False
        if row_hi - row_lo > w:
            raise ValueError(f"rows {row_lo}..{row_hi} do not fit a window of {w} rows")
        ahead = self.start >= 0 and row_lo >= self.start
        if ahead:  # forward: by whole tiles, keeping the rows already computed
            new = min(row_lo, self.start + self.tile * math.ceil((row_hi - (self.start + w)) / self.tile))
        else:  # a first fill or a jump back: the window starts a tile before what is asked
            new = max(row_lo - self.tile, row_hi - w)
        new = min(max(0, new), n - w)
        keep = max(0, self.start + w - new) if ahead else 0
        p = self._p + (new - self.start) if keep else 0
        if p + w > self._buf_h.shape[0]:  # out of buffer: the rows kept go to its front
            self._buf_h[:keep] = self._buf_h[p:p + keep]
            self._buf_s[:keep] = self._buf_s[p:p + keep]
            p = 0
        for a in range(new + keep, new + w, self.tile):
            b = min(a + self.tile, new + w)
            self._buf_h[p + a - new:p + b - new], self._buf_s[p + a - new:p + b - new] = self.compute(a, b)
        self._p, self.start = p, new
        self.height = self._buf_h[p:p + w]
        self.slope = self._buf_s[p:p + w]
        return True
