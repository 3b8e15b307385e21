"""Reference paths the closed-loop driver follows: straight, ISO 3888-1 double lane change, circle.

A path answers one question, all the lane keeper needs: how far to the left of the
path is a point ``(x, y)`` of the road plane (ISO 8855 axes, metres, left positive)?
``update`` tells it where the driver looks (only the circle keeps state: which part
of the path it is on); ``lateral_error_m`` is then a pure function of the point.
Paths are drawn in the world frame of the road's height map, so a manoeuvre that
leaves the road's width (the roads are 4 m wide) drives where the height lookup is
clamped to the grid edge: there the tyres see the outermost column of the road,
extended sideways (and the first or last row beyond the road's ends). The path
follows the geometry the user asked for; it does not bend to stay on the road.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# ISO 3888-1 (severe lane change, "double lane change"): section lengths along x [m]
ISO3888_ENTRY_M = 15.0
ISO3888_TRANSITION_1_M = 30.0
ISO3888_SIDE_LANE_M = 25.0
ISO3888_TRANSITION_2_M = 25.0
ISO3888_EXIT_M = 15.0
ISO3888_OFFSET_M = 3.5


def smooth_step(u: float) -> tuple[float, float]:
    """Quintic minimum-jerk step S(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] and its slope dS/du.

    Why quintic: slope and curvature are zero at both ends, so the path's curvature,
    and with it the steering angle a driver needs, is continuous (a cosine step has
    continuous heading but steps in curvature, which asks for a steering step).
    """
    if u <= 0.0:
        return 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)), 30.0 * u * u * (1.0 - u) ** 2


@dataclass(frozen=True)
class StraightPath:
    """The line y = offset_m (default the road's centre line, y = 0)."""

    offset_m: float = 0.0

    def lateral_error_m(self, x_m: float, y_m: float) -> float:
        return y_m - self.offset_m

    def update(self, x_m: float, y_m: float) -> None:
        """Stateless."""

    def reset(self) -> None:
        """Stateless."""


@dataclass(frozen=True)
class LaneChangePath:
    """ISO 3888-1 double lane change, centre line of the lanes, starting at ``start_x_m``.

    Sections along x: entry lane 15 m (y = 0), transition 30 m, side lane 25 m at
    ``offset_m`` (3.5 m, positive = to the left), transition 25 m, exit lane 15 m (y = 0),
    then straight on. Each transition is a quintic step (:func:`smooth_step`). Its peak
    curvature is 5.77 h / L^2: 0.032 1/m on the 25 m transition, i.e. 4.0 m/s^2 of
    lateral acceleration at 40 km/h and 16 m/s^2 at ISO's 80 km/h. The standard's
    cones leave room for a flatter line than the centre line; held to the centre line
    at 80 km/h the car asks more than the tyres can give and runs 0.5 m wide. Up to
    60 km/h the lane keeper stays within 0.18 m of it (it cuts the transitions a
    little, as pure pursuit does); on the built-in 4 m wide roads the side lane is
    beyond the road's edge, so there the tyres see the edge column.
    """

    start_x_m: float = 20.0
    offset_m: float = ISO3888_OFFSET_M

    @property
    def section_starts_m(self) -> tuple[float, float, float, float, float, float]:
        """x where the entry, transition 1, side lane, transition 2, exit lane start, and the end."""
        x0 = self.start_x_m
        x1 = x0 + ISO3888_ENTRY_M
        x2 = x1 + ISO3888_TRANSITION_1_M
        x3 = x2 + ISO3888_SIDE_LANE_M
        x4 = x3 + ISO3888_TRANSITION_2_M
        return x0, x1, x2, x3, x4, x4 + ISO3888_EXIT_M

    def reference(self, x_m: float) -> tuple[float, float]:
        """Centre-line y_ref(x) [m] and its slope dy_ref/dx."""
        x1, x3 = self.section_starts_m[1], self.section_starts_m[3]
        h = self.offset_m
        if x_m < x3:
            s, ds = smooth_step((x_m - x1) / ISO3888_TRANSITION_1_M)
            return h * s, h * ds / ISO3888_TRANSITION_1_M
        s, ds = smooth_step((x_m - x3) / ISO3888_TRANSITION_2_M)
        return h * (1.0 - s), -h * ds / ISO3888_TRANSITION_2_M

    def lateral_error_m(self, x_m: float, y_m: float) -> float:
        """Perpendicular distance to the centre line, to first order: (y - y_ref) cos(path angle)."""
        y_ref, slope = self.reference(x_m)
        return (y_m - y_ref) / math.sqrt(1.0 + slope * slope)

    def update(self, x_m: float, y_m: float) -> None:
        """Stateless."""

    def reset(self) -> None:
        """Stateless."""


class CirclePath:
    """Straight along y = 0 up to ``start_x_m``, then a circle of ``radius_m`` tangent there, forever.

    ``radius_m`` > 0 turns left (centre at y = +R), < 0 right (ISO 8855 sign). The driver
    switches from the straight to the circle once its preview point passes ``start_x_m``
    and never switches back (after a lap the circle passes the tangent point again,
    where the straight and the circle cannot be told apart by position alone): this
    one bit is the path's state, cleared by :meth:`reset`. On the 4 m wide roads the
    car spends most of a lap off the grid, where the tyres see the road's edge
    column (beside the road) or its first row (behind the road's start, the flat
    lead-in): a circle is a handling manoeuvre, for ride on a circle use a flat road.
    """

    def __init__(self, radius_m: float = 40.0, start_x_m: float = 20.0) -> None:
        self.radius_m = radius_m
        self.start_x_m = start_x_m
        self.on_circle = False

    def reset(self) -> None:
        self.on_circle = False

    def update(self, x_m: float, y_m: float) -> None:
        """The driver's preview point is at (x, y): switch to the circle once it passes the start."""
        self.on_circle = self.on_circle or x_m >= self.start_x_m

    def lateral_error_m(self, x_m: float, y_m: float) -> float:
        """Left of the path positive: on a left circle that is inside it."""
        if not self.on_circle:
            return y_m
        r = self.radius_m
        dist = math.hypot(x_m - self.start_x_m, y_m - r)
        return abs(r) - dist if r > 0 else dist - abs(r)
