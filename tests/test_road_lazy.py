"""Long runs in little memory: lazy roads and the effective-road window give exactly the whole road's run.

Bit-for-bit equality, not a tolerance: the lazy rows are the whole road's rows, the window's
effective road is the whole road's, and a run on them is the run on the whole road.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plant.road_window import RoadWindow
from plant.roads.lazy import lazy_from_grid
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from plant.tyre_envelope import effective_road
from plant.vehicle_params import VehicleParams

SAMPLES = Path(__file__).resolve().parents[2] / "shared" / "data" / "opencrg-samples"
SAMPLE = SAMPLES / "handmade_curved_banked_sloped.crg"
SPECS = ["parallel", "angled", "cleats", "fatigue", "iso8608-C:seed=5", "waves", "bump:spacing_m=30",
         "pothole:side=both", "corrugations:angle_deg=15", "mixed:seed=2,segment_m=20", str(SAMPLE)]
VP = VehicleParams()


@pytest.mark.parametrize("spec", SPECS)
def test_lazy_rows_are_the_whole_roads_rows(spec: str):
    whole = make_road(spec, length_m=150.0)
    lazy = make_road(spec, length_m=150.0, lazy=True)
    assert (lazy.nx, lazy.ny, lazy.dx_m, lazy.lead_in_m) == (whole.nx, whole.ny, whole.dx_m, whole.lead_in_m)
    assert lazy.description == whole.description
    for i0, i1 in ((0, 700), (3000, 3001), (7777, 9100), (whole.nx - 500, whole.nx)):
        np.testing.assert_array_equal(lazy.rows(i0, i1), whole.z_m[i0:i1])
    np.testing.assert_array_equal(lazy.materialize().z_m, whole.z_m)


@pytest.mark.parametrize("spec", ["cleats", "fatigue"])
def test_window_effective_road_is_the_whole_roads(spec: str):
    road = make_road(spec, length_m=120.0)
    h, s = effective_road(road, VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m)
    window = RoadWindow(lazy_from_grid(road), VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m,
                        window_m=20.0, tile_m=2.0)
    for lo, hi in ((0, 500), (400, 1500), (1200, 2100), (600, 700), (road.nx - 900, road.nx)):
        window.ensure(lo, hi)
        a, b = window.start, window.start + window.rows_n
        np.testing.assert_array_equal(window.height, h[a:b])
        np.testing.assert_array_equal(window.slope, s[a:b])
    assert window.tiles_computed > 0


@pytest.mark.parametrize(("spec", "speed"), [("fatigue", 20.0), ("iso8608-D", 90.0), ("mixed:seed=1", 50.0)])
def test_a_run_on_the_lazy_road_is_the_run_on_the_whole_road(spec: str, speed: float):
    length = road_length_for(speed, 12.0)
    scenario = Scenario(speed_kmh=speed, duration_s=12.0)
    whole = Simulator(make_road(spec, length_m=length), scenario).run()
    lazy_sim = Simulator(make_road(spec, length_m=length, lazy=True), scenario, road_window_m=30.0)
    lazy = lazy_sim.run()
    for name in whole.names:
        np.testing.assert_array_equal(lazy[name], whole[name], err_msg=name)
    assert lazy_sim.road_window.tiles_computed > 5  # the window really moved
    stepped = Simulator(make_road(spec, length_m=length, lazy=True), scenario, road_window_m=30.0)
    rows = np.array([stepped.step() for _ in range(1200)])
    np.testing.assert_array_equal(rows[:, 0], whole.columns[whole.names[1]])
