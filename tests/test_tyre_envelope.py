"""The enveloping tyre: effective road of the tandem cam, and what it does to forces and wheel speed."""

from __future__ import annotations

import numpy as np
import pytest

from plant.roads.grid import RoadGrid
from plant.roads.registry import make_road
from plant.scenario import Scenario
from plant.simulator import Simulator
from plant.tyre_envelope import effective_road
from plant.vehicle_params import VehicleParams

VP = VehicleParams()


def _road(z_of_x: np.ndarray, dx: float = 0.01) -> RoadGrid:
    return RoadGrid("test", 0.0, dx, -1.0, 1.0, np.tile(z_of_x[:, None], (1, 3)))


def _env(road: RoadGrid) -> tuple[np.ndarray, np.ndarray]:
    return effective_road(road, VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m)


def test_flat_road_has_zero_effective_height_and_slope() -> None:
    h, s = _env(_road(np.zeros(2000)))
    assert np.all(h == 0.0) and np.all(s == 0.0)


def test_long_wave_passes_unchanged() -> None:
    x = np.arange(0, 40, 0.01)
    z = 0.02 * np.sin(2 * np.pi * x / 10.0)
    h, s = _env(_road(z))
    inner = slice(500, -500)
    np.testing.assert_allclose(h[inner, 1], z[inner], atol=2e-4)
    np.testing.assert_allclose(s[inner, 1], np.gradient(z, 0.01)[inner], atol=2e-4)


def test_cleat_is_enveloped_not_followed() -> None:
    """A 35 mm x 10 cm cleat: the effective road rises over about the tyre's reach, with a bounded slope."""
    x = np.arange(0, 6, 0.01)
    z = np.where((x >= 3.0) & (x < 3.1), 0.035, 0.0)
    h, s = _env(_road(z))
    raw_slope = np.max(np.abs(np.diff(z))) / 0.01
    assert raw_slope == pytest.approx(3.5)
    assert np.max(np.abs(s[:, 1])) < 1.0  # a point follower would see a step (slope 3.5 in one cell)
    # the tyre climbs onto it, but a cleat shorter than the cam spacing never lifts both cams fully
    assert 0.8 * 0.035 < h[:, 1].max() < 0.035
    footprint = x[h[:, 1] > 1e-4]
    assert footprint[-1] - footprint[0] > 0.3  # felt well before and after the cleat


def test_wheel_speed_carries_unsprung_vertical_motion() -> None:
    """The thesis's premise: on corrugations, wheel-speed fluctuation correlates with zu_dot."""
    res = Simulator(make_road("parallel", length_m=120.0), Scenario(speed_kmh=20, duration_s=15)).run().window(5.0)
    for c in ("fl", "rl"):
        w = res[f"wheel_speed_{c}"] - np.mean(res[f"wheel_speed_{c}"])
        corr = np.corrcoef(w, res[f"zu_dot_{c}"])[0, 1]
        assert abs(corr) > 0.3, (c, corr)


def test_cleats_brake_the_car_through_the_slope_force() -> None:
    """Without drive, cleats slow the car faster than a flat road does (the normal force leans back)."""
    flat = RoadGrid("flat", 0.0, 0.05, -3.0, 0.5, np.zeros((4000, 13)))
    cleats = make_road("cleats", length_m=200.0)
    ends = []
    for road in (flat, cleats):
        sim = Simulator(road, Scenario(speed_kmh=25, duration_s=10, speed_controller=_no_drive()))
        sim.reset(_start_on_profile(sim))
        res = sim.run()
        ends.append(res["vehicle_speed"][-1])
    assert ends[1] < ends[0] - 0.3


def _no_drive():
    from plant.driver import SpeedController
    return SpeedController(kp_per_s=0.0, ki_per_s2=0.0)


def _start_on_profile(sim: Simulator) -> np.ndarray:
    return sim.initial_state()
