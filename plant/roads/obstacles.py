"""Discrete obstacles: speed bumps (the Watts profile hump) and potholes.

Speed bump: a circular arc across the full width, ``length_m`` long and ``height_m`` high (the UK
road hump regulations' Watts profile is 3.7 m and 100 mm; REFERENCES.md). For chord L and height h
the arc's radius is ``R = (L^2 / 4 + h^2) / (2 h)`` and ``z(xi) = sqrt(R^2 - (xi - L/2)^2) - (R - h)``
for ``0 <= xi <= L``.

Pothole: a basin ``depth_m`` deep whose depth follows a raised cosine along travel over
``length_m`` (``z = -depth (1 - cos(2 pi xi / L)) / 2``) and is flat across ``width_m`` with
raised-cosine edges of ``edge_m``, centred on the right, the left or both wheel tracks.

The first obstacle starts ``first_m`` after the lead-in, the next ones every ``spacing_m``
(0: only one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.family import Family, register
from plant.roads.grid_layout import GridLayout

POTHOLE_SIDES = ("right", "left", "both")


def _positions(s_m: np.ndarray, first_m: float, spacing_m: float) -> np.ndarray:
    """Distance [m] into the current obstacle's own length (negative before the first)."""
    xi = s_m - first_m
    if spacing_m > 0:
        xi = np.where(xi >= 0, np.mod(xi, spacing_m), xi)
    return xi


def watts_profile(xi_m: np.ndarray, length_m: float, height_m: float) -> np.ndarray:
    """Height [m] of a circular-arc hump of chord ``length_m`` and height ``height_m`` (0 outside)."""
    radius = (length_m**2 / 4.0 + height_m**2) / (2.0 * height_m)
    xi = np.asarray(xi_m, dtype=np.float64)
    inside = (xi >= 0) & (xi <= length_m)
    arc = np.sqrt(np.maximum(radius**2 - (xi - 0.5 * length_m) ** 2, 0.0)) - (radius - height_m)
    return np.where(inside, np.maximum(arc, 0.0), 0.0)


def _check_spacing(name: str, length_m: float, first_m: float, spacing_m: float) -> None:
    if not (length_m > 0 and first_m >= 0 and (spacing_m == 0 or spacing_m > length_m)):
        raise RoadError(f"road '{name}': need length_m > 0, first_m >= 0 and spacing_m = 0 or > length_m "
                        f"(got {length_m:g}, {first_m:g}, {spacing_m:g})")


@dataclass(frozen=True, kw_only=True)
class SpeedBump(GridLayout):
    """Watts-profile humps across the full width.

    Attributes:
        height_m: hump height [m].
        length_m: hump length along travel (the arc's chord) [m].
        first_m: start of the first hump after the lead-in [m].
        spacing_m: from one hump's start to the next [m]; 0 = a single hump.
    """

    name: str = "bump"
    height_m: float = 0.10
    length_m: float = 3.7
    first_m: float = 20.0
    spacing_m: float = 60.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_spacing(self.name, self.length_m, self.first_m, self.spacing_m)
        if not 0 < self.height_m < 0.5 * self.length_m:
            raise RoadError(f"road '{self.name}': need 0 < height_m < length_m / 2 (got {self.height_m:g})")

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        xi = _positions(x - self.lead_in_m, self.first_m, self.spacing_m)
        profile = self.window(x) * watts_profile(xi, self.length_m, self.height_m)
        z = np.repeat(profile[:, None], y.size, axis=1)
        return z

    def describe(self) -> str:
        every = f"every {self.spacing_m:g} m" if self.spacing_m else "once"
        return (f"speed bump: Watts profile {self.height_m * 1e3:g} mm x {self.length_m:g} m, first "
                f"{self.first_m:g} m after the {self.lead_in_m:g} m flat lead-in, {every}")


@dataclass(frozen=True, kw_only=True)
class Potholes(GridLayout):
    """Raised-cosine basins on one or both wheel tracks.

    Attributes:
        depth_m: depth at the centre [m].
        length_m: length along travel [m].
        width_m: width across the road, edges included [m].
        edge_m: width of each raised-cosine side edge [m].
        side: ``right``, ``left`` or ``both`` wheel tracks.
        track_m: lateral distance of the wheel tracks the holes are centred on [m].
        first_m: start of the first hole after the lead-in [m].
        spacing_m: from one hole's start to the next [m]; 0 = a single hole.
    """

    name: str = "pothole"
    depth_m: float = 0.05
    length_m: float = 0.6
    width_m: float = 0.6
    edge_m: float = 0.1
    side: str = "right"
    track_m: float = 1.6
    first_m: float = 15.0
    spacing_m: float = 25.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_spacing(self.name, self.length_m, self.first_m, self.spacing_m)
        if not (self.depth_m > 0 and self.width_m > 0 and 0 <= 2 * self.edge_m <= self.width_m):
            raise RoadError(f"road '{self.name}': need depth_m > 0, width_m > 0 and 0 <= 2 edge_m <= width_m")
        if self.side not in POTHOLE_SIDES:
            raise RoadError(f"road '{self.name}': side={self.side} is not one of {', '.join(POTHOLE_SIDES)}")

    def across(self, y_m: np.ndarray) -> np.ndarray:
        """Depth weight across the road [-]: 1 over the flat bottom, raised-cosine edges, 0 outside."""
        centres = {"right": (-0.5,), "left": (0.5,), "both": (-0.5, 0.5)}[self.side]
        weight = np.zeros_like(y_m, dtype=np.float64)
        flat = 0.5 * self.width_m - self.edge_m
        for c in centres:
            d = np.abs(y_m - c * self.track_m)
            edge = np.clip((d - flat) / self.edge_m, 0.0, 1.0) if self.edge_m > 0 else (d > flat).astype(float)
            weight = np.maximum(weight, np.where(d <= 0.5 * self.width_m, 0.5 * (1.0 + np.cos(math.pi * edge)), 0.0))
        return weight

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        xi = _positions(x - self.lead_in_m, self.first_m, self.spacing_m)
        inside = (xi >= 0) & (xi <= self.length_m)
        along = np.where(inside, 0.5 * (1.0 - np.cos(2.0 * math.pi * xi / self.length_m)), 0.0)
        z = -self.depth_m * (self.window(x) * along)[:, None] * self.across(y)[None, :]
        return z

    def describe(self) -> str:
        every = f"every {self.spacing_m:g} m" if self.spacing_m else "once"
        return (f"potholes: {self.depth_m * 1e3:g} mm deep, {self.length_m:g} m long, {self.width_m:g} m "
                f"wide on the {self.side} track(s), first {self.first_m:g} m after the {self.lead_in_m:g} m "
                f"flat lead-in, {every}")


register(Family("bump", SpeedBump, "speed bumps of the Watts profile (a circular-arc hump)"))
register(Family("pothole", Potholes, "raised-cosine potholes on one or both wheel tracks"))
