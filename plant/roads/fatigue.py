"""The thesis's fatigue road: continuous roughness for durability runs (ISO 8608 class E plus cobblestones)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.family import Family, register
from plant.roads.grid import RoadGrid
from plant.roads.grid_layout import GridLayout
from plant.roads.iso8608 import DEFAULT_SEED, ISO8608_CLASSES, Iso8608Road
from plant.roads.lazy import LazyRoad


@dataclass(frozen=True, kw_only=True)
class FatigueRoad(GridLayout):
    """Continuous roughness for durability runs: ISO 8608 field plus cobblestones.

    The cobblestone layer is a field of rectangular blocks with independent
    uniform random heights, alternate lateral rows offset by half a block (as
    laid setts are), whose edges are rounded by a gaussian filter of standard
    deviation ``edge_rounding_m / 2``. Laterally the 0.05 m grid cannot resolve
    that rounding, so block sides there are as sharp as the grid allows.

    Attributes:
        gd_n0_m3: ``Gd(n0)`` of the ISO 8608 layer [m^3] (default: class E mean).
        track_m: wheel track of the ISO 8608 layer's coherence model [m].
        block_length_m: cobblestone length along x [m].
        block_width_m: cobblestone width along y [m].
        block_amplitude_m: block heights are uniform in +-this [m].
        edge_rounding_m: length over which a block edge is rounded [m].
        stagger: offset alternate block rows by half a block length.
        seed: seed of both random layers.
    """

    name: str = "fatigue"
    gd_n0_m3: float = ISO8608_CLASSES["E"]
    track_m: float = 1.6
    block_length_m: float = 0.20
    block_width_m: float = 0.20
    block_amplitude_m: float = 0.012
    edge_rounding_m: float = 0.02
    stagger: bool = True
    seed: int = DEFAULT_SEED

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (
            self.block_length_m > 0
            and self.block_width_m > 0
            and self.block_amplitude_m >= 0
            and self.edge_rounding_m >= 0
        ):
            raise RoadError(f"road '{self.name}': block sizes must be > 0 and block_amplitude_m, edge_rounding_m >= 0")

    def roughness(self) -> Iso8608Road:
        """The ISO 8608 layer's parameters (same grid and lead-in as this road)."""
        return Iso8608Road(
            name=self.name,
            gd_n0_m3=self.gd_n0_m3,
            track_m=self.track_m,
            seed=self.seed,
            dx_m=self.dx_m,
            dy_m=self.dy_m,
            half_width_m=self.half_width_m,
            lead_in_m=self.lead_in_m,
            taper_m=self.taper_m,
        )

    def _columns(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Block row of each y, and block column of each (x, y) before the shift to 0."""
        row = np.floor((y_m - y_m[0]) / self.block_width_m + 1e-9).astype(np.int64)
        offset = 0.5 * self.block_length_m * (row % 2) if self.stagger else np.zeros(row.size)
        col = np.floor((x_m[:, None] - self.lead_in_m + offset[None, :]) / self.block_length_m + 1e-9)
        return row, col.astype(np.int64)

    def _block_table(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[int, np.ndarray]:
        """The first block column and every block's height over the whole road ``x_m`` (monotonic in x)."""
        row, ends = self._columns(x_m[[0, -1]], y_m)
        first = int(ends.min())
        rng = np.random.default_rng((self.seed, 1))
        heights = rng.uniform(-self.block_amplitude_m, self.block_amplitude_m,
                              size=(int(ends.max()) - first + 1, row.max() + 1))
        return first, heights

    def _sigma(self) -> tuple[float, float]:
        return 0.5 * self.edge_rounding_m / self.dx_m, 0.5 * self.edge_rounding_m / self.dy_m

    def _rounded(self, blocks: np.ndarray) -> np.ndarray:
        import scipy.ndimage  # here: 40 MB that only the fatigue road needs

        return scipy.ndimage.gaussian_filter(blocks, sigma=self._sigma(), mode="nearest")

    def cobblestones(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """The cobblestone layer [m] on the grid ``x_m`` x ``y_m`` (lead-in taper not applied)."""
        first, heights = self._block_table(x_m, y_m)
        row, col = self._columns(x_m, y_m)
        return self._rounded(heights[col - first, row[None, :]])

    def build(self, length_m: float) -> RoadGrid:
        """The height map [m] over ``0 .. length_m`` [m]."""
        base = self.roughness().build(length_m)
        x, y = base.x_m, base.y_m
        z = base.z_m + self.window(x)[:, None] * self.cobblestones(x, y)
        return self.grid(self.name, z, self.describe())

    def lazy(self, length_m: float) -> LazyRoad:
        """As :meth:`build`, rows when asked: the rounding filter runs on the block with a margin of its
        reach, so every row is the whole road's."""
        base = self.roughness().lazy(length_m)
        x = 0.0 + self.dx_m * np.arange(base.nx)  # as RoadGrid.x_m of the whole road
        y = base.y_m
        first, heights = self._block_table(x, y)
        reach = int(4.0 * self._sigma()[0] + 0.5) + 2  # gaussian_filter's truncate=4 radius, and some

        def rows(i0: int, i1: int) -> np.ndarray:
            lo, hi = max(0, i0 - reach), min(x.size, i1 + reach)
            row, col = self._columns(x[lo:hi], y)
            cobbles = self._rounded(heights[col - first, row[None, :]])[i0 - lo:i1 - lo]
            return base.rows(i0, i1) + self.window(x[i0:i1])[:, None] * cobbles

        return self.lazy_grid(base.nx, base.ny, rows, self.describe())

    def describe(self) -> str:
        return (
            f"fatigue road: ISO 8608 Gd(n0)={self.gd_n0_m3 * 1e6:g}e-6 m^3 plus "
            f"{self.block_length_m:g} x {self.block_width_m:g} m cobblestones +-{self.block_amplitude_m * 1e3:g} mm "
            f"with {self.edge_rounding_m * 1e3:g} mm rounded edges, seed {self.seed}, {self.lead_in_m:g} m flat lead-in"
        )


register(Family("fatigue", FatigueRoad, "the thesis's fatigue road: ISO 8608 class E plus cobblestones"))
