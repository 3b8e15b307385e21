"""The effective road around the car: a window of rows, moved forward tile by tile as the car drives.

The kernel looks the effective road up by row index; with a window it subtracts the window's first
row (``geo[6]``), an integer, from the same global position, so every lookup is bit for bit the
one on the whole road. The window's rows are computed exactly as :func:`plant.tyre_envelope.
effective_road` computes the whole road's: the cam heights from raw rows with a margin of the cam's
reach, the two cams' shift with the *global* row index (the interpolation weight of a fractional
shift depends on it in the last bit), so any tiling gives the same numbers.

Why a mirrored ring and a prefetch: computing one tile of new rows (1 m) takes about 0.8 ms on the
fatigue road, and the earlier buffer copied the rows it kept (two windows, 10 MB) to its front once
per two windows driven. Both happened inside a step, where a 500 Hz real-time step has 2 ms: a
per-cycle trace of the plant on the 500 Hz bench found about 300 of 30000 steps over 1 ms of CPU
(one per metre driven) and three or four of 9-15 ms. Here every row is stored twice, at ``row mod R``
and ``row mod R + R`` of a buffer ``2 R`` rows long (``R`` = the window plus a few tiles ahead), so
any ``R`` consecutive rows are one contiguous view and nothing is ever copied; the buffer's pages are
touched once when it is made, not in the run; and :meth:`RoadWindow.prefetch` computes the next tile
ahead of the window when the caller has the time (the real-time plant, in its idle time before a
deadline), so a step that moves the window finds its rows ready.
"""

from __future__ import annotations

import math
import time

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
    (:meth:`ensure` returns True then); :attr:`start` is the road row of their first row. Up to
    ``ahead_tiles`` tiles beyond the window can be computed in advance (:meth:`prefetch`).
    """

    def __init__(self, road: LazyRoad, cam_half_length_m: float, cam_radius_m: float, cam_spacing_m: float,
                 window_m: float = 40.0, tile_m: float = 1.0, ahead_tiles: int = 4) -> None:
        self.road = road
        self.cam = (cam_half_length_m, cam_radius_m, cam_spacing_m)
        dx = road.dx_m
        self.half = 0.5 * cam_spacing_m / dx
        self.reach = int(cam_half_length_m / dx) + math.ceil(self.half) + 2  # rows of raw road one row needs
        self.rows_n = min(road.nx, max(round(window_m / dx), 4 * round(tile_m / dx)))
        self.tile = max(1, min(round(tile_m / dx), self.rows_n // 4))
        self.ring = self.rows_n + max(0, int(ahead_tiles)) * self.tile
        """Rows the buffer holds: the window and the tiles computed ahead of it."""
        # every row twice (at row mod ring and row mod ring + ring): any ring consecutive rows are one view;
        # written once here (np.zeros maps its pages lazily) so that no page is first touched in the middle of a run
        self._buf_h = np.empty((2 * self.ring, road.ny))
        self._buf_s = np.empty((2 * self.ring, road.ny))
        self._buf_h.fill(0.0)
        self._buf_s.fill(0.0)
        self.height = self._buf_h[:self.rows_n]
        self.slope = self._buf_s[:self.rows_n]
        self.start = -1  # first row of the window; -1: not filled yet
        self.ready_hi = -1
        """Rows ``start .. ready_hi - 1`` are computed: the window and what was computed ahead of it."""
        self.tiles_computed = 0
        self.tiles_prefetched = 0
        """Of :attr:`tiles_computed`, those computed by :meth:`prefetch` (not in the step that needed them)."""
        self.tile_s = 0.0
        """Time one tile took to compute [s], a running mean (what :meth:`prefetch` needs free to start one)."""

    @property
    def rows_ahead(self) -> int:
        """Rows computed beyond the window's end (0 when the window has none ready, or is not filled)."""
        return max(0, self.ready_hi - (self.start + self.rows_n)) if self.start >= 0 else 0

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

    def _fill(self, a: int, b: int) -> None:
        """Compute rows ``a .. b - 1`` and store them at both of their places in the ring."""
        t0 = time.perf_counter()
        h, s = self.compute(a, b)
        ring, i = self.ring, 0
        while i < b - a:
            p = (a + i) % ring
            m = min(b - a - i, ring - p)
            for q in (p, p + ring):
                self._buf_h[q:q + m] = h[i:i + m]
                self._buf_s[q:q + m] = s[i:i + m]
            i += m
        dt = time.perf_counter() - t0
        self.tile_s = dt if self.tile_s == 0.0 else 0.75 * self.tile_s + 0.25 * dt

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
        first = self.ready_hi if ahead and new < self.ready_hi else new  # rows new .. ready_hi - 1 are kept
        for a in range(first, new + w, self.tile):
            self._fill(a, min(a + self.tile, new + w))
        self.start, self.ready_hi = new, max(first, new + w)
        p = new % self.ring
        self.height = self._buf_h[p:p + w]
        self.slope = self._buf_s[p:p + w]
        return True

    def prefetch(self, budget_s: float = math.inf) -> bool:
        """Compute the next tile ahead of the window, if the ring has room for it and ``budget_s`` [s] is
        at least 1.5 tiles' time (or fewer than one tile is ready ahead: the next move would compute it
        anyway); True if it did. The rows are the ones :meth:`ensure` would compute."""
        if self.start < 0:
            return False
        a = self.ready_hi
        b = min(a + self.tile, self.road.nx)
        if a >= b or b > self.start + self.ring:
            return False
        if self.rows_ahead >= self.tile and budget_s < 1.5 * self.tile_s:
            return False
        self._fill(a, b)
        self.ready_hi = b
        self.tiles_prefetched += 1
        return True
