"""The four test roads of the thesis (section 2.1) as parameter dataclasses.

Parallel corrugations (25 mm ridges across the road, heave and pitch), angled
corrugations (the ridge lines swing left and right along the road, so the two
wheels of an axle hit each ridge at different times: roll), cleats (short
trapezoidal obstacles, a harsh broadband input) and a fatigue road (ISO 8608
class E roughness plus a cobblestone layer: continuous hard shaking).

The thesis fixes only the 25 mm ridge height; the other geometry (ridge length
and spacing, cleat size and spacing, fatigue roughness) was chosen once, with
the passive car and before any controller existed, so that the passive RMS body
acceleration over the twelve road-speed scenarios falls in the range the thesis
reports (about 1-1.7 m/s^2, Tables 4.2-4.5). The figures each choice gives are
in the README.

Every road is a frozen dataclass whose fields are the geometry (SI units) and whose ``build(length_m)`` returns a
:class:`RoadGrid` over ``x = 0 .. length_m``: flat on the lead-in, blended in by
a raised-cosine taper (see :class:`plant.roads.iso8608.GridLayout`). Profiles
are positioned relative to the end of the lead-in, ``s = x - lead_in_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.family import Family, register
from plant.roads.grid_layout import GridLayout


def raised_cosine_ridges(phase: np.ndarray, spacing_m: float, ridge_length_m: float, height_m: float) -> np.ndarray:
    """Ridge heights [m]: a (1 - cos) bump of base ``ridge_length_m`` at the start of every unit of ``phase``."""
    xi = (phase - np.floor(phase)) * spacing_m
    bump = 0.5 * height_m * (1.0 - np.cos(2.0 * np.pi * xi / ridge_length_m))
    return np.where(xi < ridge_length_m, bump, 0.0)


def _check_ridges(name: str, height_m: float, ridge_length_m: float, spacing_m: float) -> None:
    if not (height_m > 0 and 0 < ridge_length_m <= spacing_m):
        raise RoadError(
            f"road '{name}': need height_m > 0 and 0 < ridge_length_m <= spacing_m "
            f"(got {height_m}, {ridge_length_m}, {spacing_m})"
        )


@dataclass(frozen=True, kw_only=True)
class ParallelCorrugations(GridLayout):
    """Full-width ridges perpendicular to travel, evenly spaced.

    Attributes:
        height_m: ridge height [m] (thesis: 25 mm).
        ridge_length_m: base length of each raised-cosine ridge along x [m].
        spacing_m: distance from one ridge start to the next [m].
    """

    name: str = "parallel"
    height_m: float = 0.025
    ridge_length_m: float = 0.4
    spacing_m: float = 1.2

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_ridges(self.name, self.height_m, self.ridge_length_m, self.spacing_m)

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        s = x - self.lead_in_m
        profile = self.window(x) * raised_cosine_ridges(
            s / self.spacing_m, self.spacing_m, self.ridge_length_m, self.height_m
        )
        z = np.repeat(profile[:, None], y.size, axis=1)
        return z

    def describe(self) -> str:
        return (
            f"parallel corrugations: {self.height_m * 1e3:g} mm raised-cosine ridges {self.ridge_length_m:g} m long "
            f"every {self.spacing_m:g} m, full width, {self.lead_in_m:g} m flat lead-in"
        )


@dataclass(frozen=True, kw_only=True)
class AngledCorrugations(GridLayout):
    """Ridges whose lines swing by a varying angle, exciting roll.

    Ridge phase is ``(s - y tan(beta(s))) / spacing`` with
    ``beta(s) = beta_max sin(2 pi s / angle_period)``, ``s = x - lead_in_m``: the
    ridges start perpendicular to travel, then alternately lean left and right.

    Attributes:
        height_m: ridge height [m].
        ridge_length_m: base length of each ridge, measured along x [m].
        spacing_m: ridge spacing along x at the centre line [m].
        beta_max_deg: largest angle between a ridge line and the y axis [deg].
        angle_period_m: distance over which the angle swings through a full cycle [m].
    """

    name: str = "angled"
    height_m: float = 0.025
    ridge_length_m: float = 0.4
    spacing_m: float = 1.2
    beta_max_deg: float = 30.0
    angle_period_m: float = 40.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_ridges(self.name, self.height_m, self.ridge_length_m, self.spacing_m)
        beta = math.radians(self.beta_max_deg)
        if not (0 <= self.beta_max_deg < 60 and self.angle_period_m > 0):
            raise RoadError(
                f"road '{self.name}': need 0 <= beta_max_deg < 60 and angle_period_m > 0 "
                f"(got {self.beta_max_deg}, {self.angle_period_m})"
            )
        # d(phase)/dx must stay positive at the road edge, or the ridge lines would fold over
        fold = self.half_width_m * beta * 2.0 * math.pi / self.angle_period_m / math.cos(beta) ** 2
        if fold >= 1.0:
            raise RoadError(
                f"road '{self.name}': ridge lines fold over at the road edge; "
                f"lower beta_max_deg or lengthen angle_period_m"
            )

    def beta_rad(self, s_m: np.ndarray) -> np.ndarray:
        """Ridge angle [rad] at distance ``s_m`` [m] after the lead-in."""
        return math.radians(self.beta_max_deg) * np.sin(2.0 * np.pi * np.asarray(s_m) / self.angle_period_m)

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        s = x - self.lead_in_m
        phase = (s[:, None] - y[None, :] * np.tan(self.beta_rad(s))[:, None]) / self.spacing_m
        z = self.window(x)[:, None] * raised_cosine_ridges(phase, self.spacing_m, self.ridge_length_m, self.height_m)
        return z

    def describe(self) -> str:
        return (
            f"angled corrugations: {self.height_m * 1e3:g} mm ridges {self.ridge_length_m:g} m long every "
            f"{self.spacing_m:g} m, angle +-{self.beta_max_deg:g} deg swinging over {self.angle_period_m:g} m, "
            f"{self.lead_in_m:g} m flat lead-in"
        )


@dataclass(frozen=True, kw_only=True)
class Cleats(GridLayout):
    """Full-width cleats of trapezoidal cross-section, evenly spaced.

    Attributes:
        height_m: cleat height [m].
        top_length_m: length of the flat top along x [m].
        ramp_length_m: horizontal length of each ramp (up and down) [m].
        spacing_m: distance from one cleat start to the next [m].
    """

    name: str = "cleats"
    height_m: float = 0.035
    top_length_m: float = 0.10
    ramp_length_m: float = 0.010
    spacing_m: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        base = 2.0 * self.ramp_length_m + self.top_length_m
        if not (self.height_m > 0 and self.ramp_length_m > 0 and self.top_length_m >= 0 and base < self.spacing_m):
            raise RoadError(
                f"road '{self.name}': need height_m > 0, ramp_length_m > 0, top_length_m >= 0 and "
                f"2 ramps + top ({base:g} m) < spacing_m ({self.spacing_m:g} m)"
            )

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        xi = np.mod(x - self.lead_in_m, self.spacing_m)
        r, t, h = self.ramp_length_m, self.top_length_m, self.height_m
        profile = self.window(x) * np.interp(xi, [0.0, r, r + t, 2.0 * r + t], [0.0, h, h, 0.0], right=0.0)
        z = np.repeat(profile[:, None], y.size, axis=1)
        return z

    def describe(self) -> str:
        return (
            f"cleats: {self.height_m * 1e3:g} mm high, {self.top_length_m * 1e3:g} mm top, "
            f"{self.ramp_length_m * 1e3:g} mm ramps, every {self.spacing_m:g} m, "
            f"full width, {self.lead_in_m:g} m flat lead-in"
        )


register(Family("parallel", ParallelCorrugations, "the thesis's parallel corrugations: 25 mm ridges across the road"))
register(Family("angled", AngledCorrugations, "the thesis's angled corrugations: ridge lines swinging left and right"))
register(Family("cleats", Cleats, "the thesis's cleats: short trapezoidal obstacles across the road"))
