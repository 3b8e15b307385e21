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


def test_window_ring_and_prefetch_give_the_whole_roads_rows_over_many_windows():
    """Driving far enough to wrap the ring several times, with tiles computed ahead in between and a jump back:
    every window is the whole road's, bit for bit, and a move into prefetched rows computes nothing."""
    road = make_road("fatigue", length_m=200.0)
    h, s = effective_road(road, VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m)
    window = RoadWindow(lazy_from_grid(road), VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m,
                        window_m=10.0, tile_m=1.0, ahead_tiles=3)
    assert window.ring == window.rows_n + 3 * window.tile
    window.ensure(0, 300)
    moves = moves_on_ready = 0
    for lo in range(0, road.nx - window.rows_n, 70):  # 19000 rows driven: the 1300-row ring wraps 14 times
        if lo % 210 == 0:  # one move in three after a full ring, the others computing in the move
            while window.prefetch():
                pass
        before = window.tiles_computed
        ready = window.ready_hi
        moved = window.ensure(lo, lo + window.rows_n // 2)
        moves += moved
        if moved and lo + window.rows_n // 2 <= ready - window.tile:  # the rows it moved onto were ready
            assert window.tiles_computed == before
            moves_on_ready += 1
        a, b = window.start, window.start + window.rows_n
        np.testing.assert_array_equal(window.height, h[a:b])
        np.testing.assert_array_equal(window.slope, s[a:b])
        assert window.height.flags.c_contiguous and window.slope.flags.c_contiguous
    assert moves > 100 and moves_on_ready > 20 and window.tiles_prefetched > 50
    window.ensure(2000, 2500)  # back down the road: filled afresh
    np.testing.assert_array_equal(window.height, h[window.start:window.start + window.rows_n])


def test_prefetch_keeps_to_its_budget_and_the_ring():
    road = make_road("cleats", length_m=120.0)
    window = RoadWindow(lazy_from_grid(road), VP.cam_half_length_m, VP.wheel_radius_m, VP.cam_spacing_m,
                        window_m=10.0, tile_m=1.0, ahead_tiles=2)
    assert not window.prefetch()  # nothing to go ahead of before the first fill
    window.ensure(0, 500)
    assert window.rows_ahead == 0 and window.tile_s > 0
    assert window.prefetch(budget_s=0.0)  # less than a tile ready: computed whatever the budget
    assert window.rows_ahead == window.tile
    assert not window.prefetch(budget_s=0.0)  # a tile ready and no time: left for later
    assert window.prefetch(budget_s=1.0)
    assert not window.prefetch(budget_s=1.0)  # the ring is full: two tiles ahead of the window
    assert window.rows_ahead == 2 * window.tile and window.tiles_prefetched == 2


def test_a_lazy_run_prefetched_between_steps_is_the_whole_roads_run_and_steps_compute_no_road():
    length = road_length_for(20.0, 12.0)
    scenario = Scenario(speed_kmh=20.0, duration_s=12.0)
    whole = Simulator(make_road("fatigue", length_m=length), scenario).run()
    sim = Simulator(make_road("fatigue", length_m=length, lazy=True), scenario, road_window_m=20.0)
    filled = sim.road_window.tiles_computed
    sim.warm_up()  # the kernel on copies: nothing of the run changes
    rows = []
    for _ in range(1200):
        rows.append(sim.step())
        sim.prefetch_road(budget_s=0.0)  # only when less than a tile is ready: the least a plant does
    np.testing.assert_array_equal(np.array(rows)[:, 0], whole.columns[whole.names[1]])
    w = sim.road_window
    assert w.tiles_prefetched > 30 and w.tiles_computed - w.tiles_prefetched == filled  # no step computed road


def test_the_realtime_plant_computes_its_road_in_idle_time():
    """The plant node's real-time loop (in simulated time here: plant.pacer.SteppedPacer) prefetches the road
    between cycles, so no step computes any; its summary says so."""
    import can

    from dbc.contract import load_contract
    from plant.can_node import PlantNode
    from plant.pacer import SteppedPacer

    scenario = Scenario(speed_kmh=30.0, duration_s=6.0, damper_mode="semi-active")
    sim = Simulator(make_road("cleats", length_m=road_length_for(30.0, 6.0), lazy=True), scenario, road_window_m=20.0)
    filled = sim.road_window.tiles_computed
    bus = can.Bus(interface="virtual", channel="prefetch", receive_own_messages=False)
    try:
        node = PlantNode(sim, bus, load_contract(), keep_rows=False)
        node.run_realtime(600, pacer=SteppedPacer())
    finally:
        bus.shutdown()
    summary = node.node_summary()
    assert summary["road_tiles_in_step"] == filled
    assert summary["road_tiles_prefetched"] >= 40  # 50 m driven on 1 m tiles
