"""A road computed block by block: the height map of a long run, never held whole.

A 600 s run on the fatigue road at 20 km/h is 342 000 x 81 elevations, 222 MB as float64, and the
tyre's effective road triples that. A :class:`LazyRoad` knows its grid but computes rows only when
asked (``rows(i0, i1)``), from the same formulas and the same random draws as the whole road, so
the rows are bit for bit those of :meth:`materialize` (tests/test_road_lazy.py). The simulator keeps
only a window of the effective road around the car (:mod:`plant.road_window`).

Families build their lazy form with ``lazy(length_m)``; one without its own computes the whole
road once and serves slices of it (correct, but no memory saved).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from plant.roads.grid import RoadGrid


@dataclass(frozen=True)
class LazyRoad:
    """The grid of a road and a function that computes any block of its rows [m]."""

    name: str
    x0_m: float
    dx_m: float
    y0_m: float
    dy_m: float
    nx: int
    ny: int
    compute_rows: Callable[[int, int], np.ndarray] = field(repr=False)
    lead_in_m: float = 0.0
    description: str = ""
    period_m: float = 0.0

    @property
    def length_m(self) -> float:
        return self.dx_m * (self.nx - 1)

    @property
    def x_end_m(self) -> float:
        return self.x0_m + self.length_m

    @property
    def y_m(self) -> np.ndarray:
        return self.y0_m + self.dy_m * np.arange(self.ny)

    def rows(self, i0: int, i1: int) -> np.ndarray:
        """Elevations of rows ``i0 .. i1 - 1`` [m], shape (i1 - i0, ny), float64."""
        i0, i1 = max(0, int(i0)), min(self.nx, int(i1))
        return np.ascontiguousarray(self.compute_rows(i0, i1), dtype=np.float64)

    def materialize(self) -> RoadGrid:
        """The whole road as a :class:`RoadGrid` (what ``build`` returns)."""
        return RoadGrid(self.name, self.x0_m, self.dx_m, self.y0_m, self.dy_m, self.rows(0, self.nx),
                        self.lead_in_m, self.description, self.period_m)


def lazy_from_grid(road: RoadGrid) -> LazyRoad:
    """A materialised road served as a lazy one (slices of its grid)."""
    return LazyRoad(road.name, road.x0_m, road.dx_m, road.y0_m, road.dy_m, road.nx, road.ny,
                    lambda i0, i1: road.z_m[i0:i1], road.lead_in_m, road.description, road.period_m)
