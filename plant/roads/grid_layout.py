"""The grid and lead-in every generated road shares, and the two ways a road comes out of it.

A family is a frozen dataclass on top of :class:`GridLayout`: its own fields are the road's
geometry, the layout's the grid (spacing, width) and the flat lead-in with its raised-cosine taper.
A family that can say the height of a row from that row's x alone implements :meth:`surface` and
:meth:`describe`; :meth:`build` (the whole road) and :meth:`lazy` (rows when asked) then agree bit
for bit, because both evaluate the same formula on the same x values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.grid import RoadGrid
from plant.roads.lazy import LazyRoad, lazy_from_grid


@dataclass(frozen=True, kw_only=True)
class GridLayout:
    """Grid and lead-in shared by every generated road.

    The road spans ``x = 0 .. length_m``; it is flat (z = 0) on the lead-in, so
    the vehicle settles before the profile starts, then a raised-cosine taper
    of ``taper_m`` blends the profile in without a step.

    Attributes:
        dx_m: grid spacing along travel [m].
        dy_m: grid spacing across the road [m].
        half_width_m: the grid spans y = -half_width_m .. +half_width_m [m].
        lead_in_m: flat lead-in at the start [m].
        taper_m: length of the raised-cosine blend after the lead-in [m].
    """

    dx_m: float = 0.01
    dy_m: float = 0.05
    half_width_m: float = 2.0
    lead_in_m: float = 15.0
    taper_m: float = 2.0

    def __post_init__(self) -> None:
        if not (self.dx_m > 0 and self.dy_m > 0 and self.half_width_m > 0):
            raise RoadError(
                f"road grid: dx_m={self.dx_m}, dy_m={self.dy_m} and half_width_m={self.half_width_m} must be > 0"
            )
        if not (self.lead_in_m >= 0 and self.taper_m >= 0):
            raise RoadError(f"road grid: lead_in_m={self.lead_in_m} and taper_m={self.taper_m} must be >= 0")

    def x_axis(self, name: str, length_m: float) -> np.ndarray:
        """Grid x [m] from 0 to ``length_m``; the road must be longer than lead-in + taper."""
        if not (math.isfinite(length_m) and length_m > self.lead_in_m + self.taper_m):
            raise RoadError(
                f"road '{name}': length {length_m} m must exceed lead-in + taper "
                f"({self.lead_in_m + self.taper_m:g} m); pass a longer length"
            )
        return self.dx_m * np.arange(round(length_m / self.dx_m) + 1)

    def y_axis(self) -> np.ndarray:
        """Grid y [m], right edge first (y grows to the left)."""
        ny = round(2.0 * self.half_width_m / self.dy_m) + 1
        return -self.half_width_m + self.dy_m * np.arange(ny)

    def window(self, x_m: np.ndarray) -> np.ndarray:
        """Profile weight [-]: 0 on the lead-in, raised cosine over the taper, then 1."""
        s = np.asarray(x_m, dtype=np.float64) - self.lead_in_m
        if self.taper_m == 0:
            return (s >= 0).astype(np.float64)
        t = np.clip(s / self.taper_m, 0.0, 1.0)
        return 0.5 * (1.0 - np.cos(np.pi * t))

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``.

        Families whose height at a row depends only on that row's x implement this (and
        :meth:`describe`); :meth:`build` and :meth:`lazy` then come for free and agree bit for bit.
        """
        raise NotImplementedError

    def describe(self) -> str:
        """One line saying what the road is."""
        raise NotImplementedError

    def build(self, length_m: float) -> RoadGrid:
        """The height map [m] over ``0 .. length_m`` [m]."""
        return self.grid(self.name, self.surface(self.x_axis(self.name, length_m), self.y_axis()), self.describe())

    def lazy(self, length_m: float) -> LazyRoad:
        """The same road as :meth:`build`, its rows computed when asked (long runs in little memory)."""
        if type(self).surface is GridLayout.surface:  # no row-wise formula: serve the whole road's slices
            return lazy_from_grid(self.build(length_m))
        x, y = self.x_axis(self.name, length_m), self.y_axis()
        return self.lazy_grid(x.size, y.size, lambda i0, i1: self.surface(x[i0:i1], y), self.describe())

    def lazy_grid(self, nx: int, ny: int, rows, description: str) -> LazyRoad:
        """A :class:`LazyRoad` on this layout's grid (as :meth:`grid` for a whole one)."""
        return LazyRoad(self.name, 0.0, self.dx_m, -self.half_width_m, self.dy_m, nx, ny, rows, self.lead_in_m,
                        description)

    def grid(self, name: str, z_m: np.ndarray, description: str) -> RoadGrid:
        """Wrap a height map built on :meth:`x_axis` x :meth:`y_axis` into a :class:`RoadGrid`."""
        return RoadGrid(
            name=name,
            x0_m=0.0,
            dx_m=self.dx_m,
            y0_m=-self.half_width_m,
            dy_m=self.dy_m,
            z_m=z_m,
            lead_in_m=self.lead_in_m,
            description=description,
        )
