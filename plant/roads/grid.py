"""The road as the plant sees it: a height map z(x, y) on a regular grid.

x runs along the direction of travel, y to the left (ISO 8855 axes), both in
metres; z is the surface elevation in metres. Left and right wheels therefore
see different heights, which is what excites roll. Every road source (the
synthetic test roads, ISO 8608 random roads, OpenCRG files) produces a
:class:`RoadGrid`; the tyre's enveloping model and the simulator consume it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from plant.errors import RoadError


@dataclass(frozen=True)
class RoadGrid:
    """A regular-grid height map.

    Attributes:
        name: short identifier (``parallel``, ``iso8608-C``, a file stem ...).
        x0_m: x of the first grid row [m].
        dx_m: grid spacing along x [m].
        y0_m: y of the first grid column [m] (the right edge; y grows to the left).
        dy_m: grid spacing along y [m].
        z_m: elevations [m], shape (nx, ny), float64, C-contiguous.
        lead_in_m: length of the flat lead-in at the start of the road [m]; data
            recorded on it is what the thesis discards.
        description: one line saying what the road is and how it was made.
        period_m: the length after which the profile past the lead-in repeats exactly (a placed
            patch: two copies, one mirrored), so an endless run laps it without a step; 0 = none.
    """

    name: str
    x0_m: float
    dx_m: float
    y0_m: float
    dy_m: float
    z_m: np.ndarray = field(repr=False)
    lead_in_m: float = 0.0
    description: str = ""
    period_m: float = 0.0

    def __post_init__(self) -> None:
        z = np.ascontiguousarray(self.z_m, dtype=np.float64)
        if z.ndim != 2 or z.shape[0] < 2 or z.shape[1] < 2:
            raise RoadError(f"road '{self.name}': height map must be 2-D with at least 2x2 points, got shape {z.shape}")
        if not np.all(np.isfinite(z)):
            raise RoadError(f"road '{self.name}': height map contains NaN or infinite values")
        if not (self.dx_m > 0 and self.dy_m > 0):
            raise RoadError(f"road '{self.name}': grid spacing must be positive (dx={self.dx_m}, dy={self.dy_m})")
        object.__setattr__(self, "z_m", z)

    @property
    def nx(self) -> int:
        return int(self.z_m.shape[0])

    @property
    def ny(self) -> int:
        return int(self.z_m.shape[1])

    @property
    def x_m(self) -> np.ndarray:
        """Grid x coordinates [m]."""
        return self.x0_m + self.dx_m * np.arange(self.nx)

    @property
    def y_m(self) -> np.ndarray:
        """Grid y coordinates [m]."""
        return self.y0_m + self.dy_m * np.arange(self.ny)

    @property
    def length_m(self) -> float:
        return self.dx_m * (self.nx - 1)

    @property
    def x_end_m(self) -> float:
        return self.x0_m + self.length_m

    def height(self, x_m: np.ndarray | float, y_m: np.ndarray | float) -> np.ndarray:
        """Bilinear elevation at (x, y) [m]; clamped to the grid's edges outside it."""
        x = np.asarray(x_m, dtype=np.float64)
        y = np.asarray(y_m, dtype=np.float64)
        fx = np.clip((x - self.x0_m) / self.dx_m, 0.0, self.nx - 1.000001)
        fy = np.clip((y - self.y0_m) / self.dy_m, 0.0, self.ny - 1.000001)
        ix = np.floor(fx).astype(np.int64)
        iy = np.floor(fy).astype(np.int64)
        tx = fx - ix
        ty = fy - iy
        z = self.z_m
        return (
            z[ix, iy] * (1 - tx) * (1 - ty)
            + z[ix + 1, iy] * tx * (1 - ty)
            + z[ix, iy + 1] * (1 - tx) * ty
            + z[ix + 1, iy + 1] * tx * ty
        )
