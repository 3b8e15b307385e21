"""A random concatenation of road families: ``mixed:seed=S,segment_m=40,families=waves+bump+...``.

The road after the lead-in is cut into segments of ``segment_m``; each segment is drawn (uniformly,
with the road's own seeded generator) from ``families`` with that family's default parameters and,
for random families, a seed drawn from the same generator. Neighbouring segments cross-fade over
``blend_m`` with a raised cosine, so there is no step at a join; the whole road then gets the usual
flat lead-in and taper. The description lists the segments, so a run says what it drove on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

import plant.roads.fatigue
import plant.roads.obstacles
import plant.roads.profiles
import plant.roads.synthetic  # noqa: F401  (these register the families a mix may draw from)
from plant.errors import RoadError
from plant.roads import family as families
from plant.roads.family import Family, register
from plant.roads.grid import RoadGrid
from plant.roads.grid_layout import GridLayout
from plant.roads.iso8608 import DEFAULT_SEED

DEFAULT_MIX = "iso8608-B+iso8608-C+iso8608-D+waves+bump+pothole+corrugations+cleats"


@dataclass(frozen=True, kw_only=True)
class Mixed(GridLayout):
    """Segments of randomly chosen families.

    Attributes:
        families: the candidates, joined by ``+`` (no ``mixed`` among them).
        segment_m: length of each segment along travel [m].
        blend_m: length of the raised-cosine cross-fade at each join [m].
        seed: seed of the draws (families and their seeds).
    """

    name: str = "mixed"
    families: str = DEFAULT_MIX
    segment_m: float = 40.0
    blend_m: float = 2.0
    seed: int = DEFAULT_SEED

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.segment_m > 0 and 0 <= self.blend_m < self.segment_m):
            raise RoadError(f"road '{self.name}': need segment_m > 0 and 0 <= blend_m < segment_m")
        for name in self.candidates():
            fam = families.find(name)
            if fam is None or fam.name == self.name:
                raise RoadError(f"road '{self.name}': '{name}' in families= is not a family it can mix; "
                                f"use some of {', '.join(n for n in families.names() if n != self.name)}")

    def candidates(self) -> tuple[str, ...]:
        return tuple(n.strip() for n in self.families.split("+") if n.strip())

    def draw(self, n_segments: int) -> list[tuple[Family, int]]:
        """The family and seed of each segment, in order (deterministic by ``seed``)."""
        rng = np.random.default_rng((self.seed, 2))
        names = self.candidates()
        picks = rng.integers(0, len(names), size=n_segments)
        seeds = rng.integers(0, 2**31 - 1, size=n_segments)
        return [(families.get(names[int(k)]), int(s)) for k, s in zip(picks, seeds, strict=True)]

    def segment(self, fam: Family, seed: int, length_m: float) -> np.ndarray:
        """One segment's height map on this road's grid, starting at its own s = 0 (no lead-in)."""
        params = fam.make({"seed": seed} if fam.seeded else {})
        params = replace(params, dx_m=self.dx_m, dy_m=self.dy_m, half_width_m=self.half_width_m,
                         lead_in_m=0.0, taper_m=0.0)
        return params.build(length_m).z_m

    def build(self, length_m: float) -> RoadGrid:
        """The height map [m] over ``0 .. length_m`` [m]."""
        x = self.x_axis(self.name, length_m)
        y = self.y_axis()
        start = round(self.lead_in_m / self.dx_m)
        seg_n = round(self.segment_m / self.dx_m)
        blend_n = round(self.blend_m / self.dx_m)
        n_after = x.size - start
        n_segments = max(1, -(-n_after // seg_n))
        z = np.zeros((x.size, y.size))
        drawn = self.draw(n_segments)
        for k, (fam, seed) in enumerate(drawn):
            i0 = start + k * seg_n
            n = min(seg_n + blend_n, x.size - i0)
            part = self.segment(fam, seed, max(n - 1, 2) * self.dx_m)[:n]
            if k == 0:
                z[i0:i0 + n] = part
            else:  # cross-fade from the previous segment (already written) into this one
                w = 0.5 * (1.0 - np.cos(np.pi * np.clip(np.arange(n) / max(blend_n, 1), 0.0, 1.0)))
                z[i0:i0 + n] = z[i0:i0 + n] * (1.0 - w[:, None]) + part * w[:, None]
        z *= self.window(x)[:, None]
        listing = ", ".join(f"{fam.name}" + (f"(seed {s})" if fam.seeded else "") for fam, s in drawn)
        description = (f"mixed: {self.segment_m:g} m segments, {self.blend_m:g} m cross-fades, seed {self.seed}: "
                       f"{listing}; {self.lead_in_m:g} m flat lead-in")
        return self.grid(self.name, z, description)


register(Family("mixed", Mixed, "a random concatenation of families, cross-faded at the joins"))
