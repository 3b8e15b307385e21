"""Periodic road profiles beyond the thesis: long waves that excite the body modes, generic corrugations.

The four thesis roads all excite the car above its 1.04 Hz heave mode, where a softer damper always
wins. :class:`Waves` puts energy at the body modes themselves: a wavelength of 12 m is 1.16 Hz at
50 km/h. :class:`Corrugations` is the thesis's parallel-corrugation geometry with every dimension
and a fixed ridge angle as parameters.

Both are built on the shared grid (flat lead-in, raised-cosine taper; :class:`GridLayout`), with
profiles positioned from the end of the lead-in, ``s = x - lead_in_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plant.errors import RoadError
from plant.roads.family import Family, register
from plant.roads.grid_layout import GridLayout
from plant.roads.synthetic import _check_ridges, raised_cosine_ridges


def track_blend(y_m: np.ndarray, track_m: float) -> np.ndarray:
    """Weight of the left track across the road [-]: 0 on the right track and beyond, 1 on the left."""
    return np.clip((np.asarray(y_m) + 0.5 * track_m) / track_m, 0.0, 1.0)


@dataclass(frozen=True, kw_only=True)
class Waves(GridLayout):
    """Long sinusoidal undulations: ``z = amplitude sin(2 pi s / wavelength + phase)``.

    The right wheel track has phase 0, the left track ``phase_lr_deg`` (0: both in phase, heave and
    pitch; 180: opposite, roll); the height blends linearly between the tracks and is held outside.

    Attributes:
        wavelength_m: wavelength along travel [m] (12 m: 1.16 Hz at 50 km/h, near the heave mode).
        amplitude_m: half the peak-to-peak height [m].
        phase_lr_deg: phase of the left track relative to the right [deg].
        track_m: lateral distance of the two wheel tracks [m].
    """

    name: str = "waves"
    wavelength_m: float = 12.0
    amplitude_m: float = 0.02
    phase_lr_deg: float = 0.0
    track_m: float = 1.6

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.wavelength_m >= 4 * self.dx_m and self.amplitude_m >= 0 and self.track_m > 0):
            raise RoadError(f"road '{self.name}': need wavelength_m >= 4 dx_m ({4 * self.dx_m:g} m), "
                            f"amplitude_m >= 0 and track_m > 0")

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        s = x - self.lead_in_m
        arg = 2.0 * np.pi * s / self.wavelength_m
        right = self.amplitude_m * np.sin(arg)
        left = self.amplitude_m * np.sin(arg + math.radians(self.phase_lr_deg))
        w = self.window(x)[:, None]
        z = w * (right[:, None] + (left - right)[:, None] * track_blend(y, self.track_m)[None, :])
        return z

    def describe(self) -> str:
        return (f"waves: {self.amplitude_m * 1e3:g} mm amplitude, {self.wavelength_m:g} m wavelength, "
                f"left track {self.phase_lr_deg:g} deg after the right, {self.lead_in_m:g} m flat lead-in")


@dataclass(frozen=True, kw_only=True)
class Corrugations(GridLayout):
    """Raised-cosine ridges at a fixed angle: ridge phase ``(s - y tan(angle)) / spacing``.

    Attributes:
        height_m: ridge height [m].
        ridge_length_m: base length of each ridge along x [m].
        spacing_m: distance from one ridge start to the next along x [m].
        angle_deg: angle between the ridge lines and the y axis [deg] (0: across the road).
    """

    name: str = "corrugations"
    height_m: float = 0.025
    ridge_length_m: float = 0.4
    spacing_m: float = 1.2
    angle_deg: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_ridges(self.name, self.height_m, self.ridge_length_m, self.spacing_m)
        if not -60.0 < self.angle_deg < 60.0:
            raise RoadError(f"road '{self.name}': angle_deg={self.angle_deg:g} must lie within -60 .. 60")

    def surface(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Elevations [m] on the rows at ``x`` (a slice of :meth:`x_axis`) and the columns ``y``."""
        s = x - self.lead_in_m
        phase = (s[:, None] - y[None, :] * math.tan(math.radians(self.angle_deg))) / self.spacing_m
        z = self.window(x)[:, None] * raised_cosine_ridges(phase, self.spacing_m, self.ridge_length_m, self.height_m)
        return z

    def describe(self) -> str:
        return (f"corrugations: {self.height_m * 1e3:g} mm ridges {self.ridge_length_m:g} m long every "
                f"{self.spacing_m:g} m at {self.angle_deg:g} deg, {self.lead_in_m:g} m flat lead-in")


register(Family("waves", Waves, "long sinusoidal undulations that excite the body modes"))
register(Family("corrugations", Corrugations, "raised-cosine ridges at a fixed angle, every dimension a parameter"))
