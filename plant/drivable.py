"""Whether a road is within what the vehicle model covers, checked before a run starts.

The model's body kinematics are small-angle and its tyres are single-contact: a road that tilts the
car by tens of degrees, or throws it off half-metre steps every metre, makes the integration
diverge (the state runs off to kilometres within seconds) instead of producing a crash the model
does not have. Such inputs exist: OpenCRG's own grid test files ``handmade_platform.crg`` (0.5 m
saw teeth every metre, grade 50 %) and ``handmade_vtest.crg`` (a cross-section from -3.3 m to
+2.2 m). They are refused with one line that says which slope where, rather than returning NaN.

The check reads the effective road (after the tyre's enveloping) at the two wheel tracks: the
steepest grade a tyre climbs, and the steepest cross slope between the tracks. The limits are
above every generated road at its default roughness up to ISO 8608 class F (the fatigue road's
steepest effective grade is 0.26, cleats 0.19) and above any public road (grades up to about 30 %,
cross slopes about 8 %).
"""

from __future__ import annotations

import numpy as np

from plant.errors import RoadError
from plant.roads.grid import RoadGrid
from plant.roads.lazy import LazyRoad

MAX_GRADE = 0.45
"""Steepest effective grade a tyre may climb [-] (0.45 = 24 deg)."""
MAX_CROSS_SLOPE = 0.35
"""Steepest cross slope between the wheel tracks [-] (0.35 = 19 deg)."""


def check_drivable(road: RoadGrid | LazyRoad, height_m: np.ndarray, slope: np.ndarray, track_m: float,
                   row0: int = 0) -> None:
    """RoadError if the effective road ``height_m`` / ``slope`` (rows ``row0 ..`` of ``road``) is out of range."""
    y = road.y_m
    cols = [int(np.argmin(np.abs(y - s * 0.5 * track_m))) for s in (-1.0, 1.0)]
    grades = np.abs(slope[:, cols])
    worst = np.unravel_index(int(np.argmax(grades)), grades.shape)
    if grades[worst] > MAX_GRADE:
        x = road.x0_m + (row0 + worst[0]) * road.dx_m
        raise RoadError(f"road '{road.name}': its effective grade reaches {100 * grades[worst]:.0f} % at x = "
                        f"{x:.1f} m, beyond what the vehicle model covers ({100 * MAX_GRADE:.0f} %): the road is "
                        "not drivable (small-angle body, single-contact tyres); use a smoother road")
    span = y[cols[1]] - y[cols[0]]
    if span > 0:
        cross = np.abs(height_m[:, cols[1]] - height_m[:, cols[0]]) / span
        i = int(np.argmax(cross))
        if cross[i] > MAX_CROSS_SLOPE:
            x = road.x0_m + (row0 + i) * road.dx_m
            raise RoadError(f"road '{road.name}': its cross slope between the wheel tracks reaches "
                            f"{100 * cross[i]:.0f} % at x = {x:.1f} m, beyond what the vehicle model covers "
                            f"({100 * MAX_CROSS_SLOPE:.0f} %): the road is not drivable")
