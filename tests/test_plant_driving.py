"""Driving situations: the lane keeper, the manoeuvre paths and the speed profiles, against hand results."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant import layout as L
from plant.driver import Steering
from plant.errors import ScenarioError
from plant.lane_keeper import LaneKeeper
from plant.paths import LaneChangePath
from plant.roads.grid import RoadGrid
from plant.roads.registry import make_road, road_length_for
from plant.scenario import PostRigInput, Scenario
from plant.sensor_errors import ChannelError, SensorErrors
from plant.simulator import Simulator
from plant.speed_profile import SpeedProfile
from plant.vehicle_params import G_MPS2, VehicleParams

VP = VehicleParams()
LANE_KEEP = Steering(kind="straight", lane_keeping=True)


def flat_road(length_m: float = 600.0) -> RoadGrid:
    return RoadGrid("flat", 0.0, 0.05, -3.0, 0.5, np.zeros((int(length_m / 0.05) + 1, 13)))


def roll_stiffness_npmrad(vp: VehicleParams) -> float:
    """Springs in series with tyres, per axle, times track^2 / 2 (the model has no anti-roll bars)."""
    k_f = vp.spring_front_npm * vp.tyre_stiffness_npm / (vp.spring_front_npm + vp.tyre_stiffness_npm)
    k_r = vp.spring_rear_npm * vp.tyre_stiffness_npm / (vp.spring_rear_npm + vp.tyre_stiffness_npm)
    return k_f * vp.track_front_m ** 2 / 2 + k_r * vp.track_rear_m ** 2 / 2


@pytest.mark.slow
@pytest.mark.parametrize("speed_kmh", [20.0, 80.0])
@pytest.mark.parametrize("road", ["iso8608-D", "fatigue", "cleats", "angled"])
def test_lane_keeper_holds_the_lane_within_5_cm_for_60_s(road: str, speed_kmh: float) -> None:
    res = Simulator(make_road(road, length_m=road_length_for(speed_kmh, 60.0)),
                    Scenario(speed_kmh=speed_kmh, duration_s=60.0, steering=LANE_KEEP)).run()
    assert np.max(np.abs(res["position_y"])) < 0.05
    assert res.metadata["closed_loop_steering"] is True
    # the rate channel is the slope of the angle's ramp over each period
    angle = np.concatenate([[0.0], res["steer_wheel_angle"]])
    np.testing.assert_allclose(res["steer_wheel_rate"], np.diff(angle) / 0.01, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("keeper", [LaneKeeper(prediction_time_s=0.0, lag_s=0.0), LaneKeeper()],
                         ids=["pure-pursuit", "default"])
def test_lateral_step_matches_the_kinematic_design(keeper: LaneKeeper) -> None:
    """At 5 km/h the car is kinematic: e'' + b (T_p + T_d) e' + b e = 0 with b = 2 / (T_p (T_p + 2 T_d))."""
    v = 5.0 / 3.6
    tp, td = keeper.preview_m(v) / v, keeper.prediction_time_s
    b = 2.0 / (tp * (tp + 2.0 * td))
    wn, zeta = math.sqrt(b), b * (tp + td) / (2.0 * math.sqrt(b))
    t_peak = math.pi / (wn * math.sqrt(1 - zeta ** 2))
    overshoot = math.exp(-zeta * wn * t_peak)
    if keeper.prediction_time_s == 0:
        assert zeta == pytest.approx(1 / math.sqrt(2)) and overshoot == pytest.approx(0.0432, abs=1e-4)
    sim = Simulator(flat_road(), Scenario(speed_kmh=5.0, duration_s=40.0,
                                          steering=Steering(lane_keeping=True, lane_keeper=keeper)))
    x0 = sim.initial_state()
    x0[L.S_Y] = 0.1
    sim.reset(x0)
    rear_y = []
    for _ in range(round(1.5 * t_peak / 0.01)):
        sim.step()
        rear_y.append(sim.state[L.S_Y] - VP.cog_to_rear_m * math.sin(sim.state[L.S_PSI]))
    k = int(np.argmin(rear_y))
    assert -rear_y[k] / 0.1 == pytest.approx(overshoot, abs=0.003)
    assert (k + 1) * 0.01 == pytest.approx(t_peak, rel=0.03)


def test_closed_loop_run_equals_step_loop_bit_for_bit() -> None:
    road = make_road("iso8608-C", length_m=road_length_for(50.0, 8.0))
    scen = Scenario(speed_kmh=30.0, duration_s=8.0, steering=Steering(kind="lane-change", path_start_x_m=5.0),
                    speed_profile=SpeedProfile.accelerate(30.0, 50.0))
    errs = SensorErrors({"accel_y": ChannelError(noise_std=0.05, lsb=0.01)}, seed=3)
    sim = Simulator(road, scen, sensor_errors=errs)
    offline = sim.run()
    again = sim.run()  # run() resets the driver and its path too
    stepped = Simulator(road, scen, sensor_errors=errs)
    rows = np.array([stepped.step() for _ in range(len(offline))])
    for i, name in enumerate(L.CHANNELS):
        assert np.array_equal(rows[:, i], offline[name]), name
        assert np.array_equal(again[name], offline[name]), name
    assert np.max(offline["position_y"]) > 3.0  # it did change lanes


def test_library_default_stays_open_loop_and_kinds_are_checked() -> None:
    assert not Steering().closed_loop and not Steering(kind="sine").closed_loop
    assert LANE_KEEP.closed_loop and Steering(kind="lane-change").closed_loop and Steering(kind="circle").closed_loop
    res = Simulator(make_road("fatigue", length_m=80.0), Scenario(speed_kmh=20.0, duration_s=3.0)).run()
    assert not np.any(res["steer_wheel_angle"]) and res.metadata["closed_loop_steering"] is False
    constant = Simulator(make_road("fatigue", length_m=80.0),
                         Scenario(speed_kmh=20.0, duration_s=3.0, speed_profile=SpeedProfile())).run()
    assert all(np.array_equal(res[n], constant[n]) for n in res.names)
    with pytest.raises(ScenarioError, match="lane keeping goes with straight"):
        Steering(kind="sine", lane_keeping=True)
    with pytest.raises(ScenarioError, match="radius"):
        Steering(kind="circle", circle_radius_m=5.0)
    with pytest.raises(ScenarioError, match="closed loop"):
        LANE_KEEP.angle_and_rate(np.zeros(3))
    posts = PostRigInput(np.array([0.0, 2.0]), np.zeros((4, 2)))
    with pytest.raises(ScenarioError, match="no path"):
        Simulator(posts, Scenario(speed_kmh=0.0, duration_s=1.0, steering=LANE_KEEP))


def test_lane_change_path_is_iso_3888_1_with_continuous_curvature() -> None:
    p = LaneChangePath(start_x_m=20.0)
    assert p.section_starts_m == (20.0, 35.0, 65.0, 90.0, 115.0, 130.0)
    assert p.reference(35.0) == (0.0, 0.0) and p.reference(70.0) == (3.5, 0.0) and p.reference(115.0) == (0.0, 0.0)
    assert p.reference(50.0)[0] == pytest.approx(1.75) and p.reference(102.5)[0] == pytest.approx(1.75)
    x = np.arange(20.0, 140.0, 0.01)
    y = np.array([p.reference(v)[0] for v in x])
    curvature = np.diff(y, 2) / 0.01 ** 2
    # no step in curvature anywhere: per 1 cm it changes by at most h 60 / L^3 dx = 1.3e-4 1/m (a cosine
    # transition would step by h pi^2 / (2 L^2) = 0.028 1/m where it starts)
    assert np.max(np.abs(np.diff(curvature))) < 2e-4
    # the quintic's peak |S''| is 10 / sqrt(3): h 10 / (sqrt(3) L^2) on each transition
    assert np.max(np.abs(curvature[x[1:-1] < 80])) == pytest.approx(3.5 * 10 / math.sqrt(3) / 30 ** 2, rel=1e-3)
    assert np.max(np.abs(curvature)) == pytest.approx(3.5 * 10 / math.sqrt(3) / 25 ** 2, rel=1e-3)


def test_lane_change_is_driven_along_the_centre_line() -> None:
    res = Simulator(flat_road(), Scenario(speed_kmh=40.0, duration_s=16.0,
                                          steering=Steering(kind="lane-change"))).run()
    x, y = res["position_x"], res["position_y"]
    p = LaneChangePath()
    err = np.array([p.lateral_error_m(a, b) for a, b in zip(x, y, strict=True)])
    assert np.max(np.abs(err)) < 0.25  # measured 0.18 m: pure pursuit cuts the transitions a little
    assert np.all(np.abs(y[(x > 72) & (x < 85)] - 3.5) < 0.1)
    assert np.max(np.abs(y[x > 135])) < 0.01 and np.max(np.abs(y[x < 30])) < 1e-4


@pytest.mark.parametrize("radius_m", [40.0, -40.0])
def test_circle_holds_its_radius_and_the_steady_state_matches_hand_calculation(radius_m: float) -> None:
    res = Simulator(flat_road(), Scenario(speed_kmh=30.0, duration_s=25.0,
                                          steering=Steering(kind="circle", circle_radius_m=radius_m))).run()
    late = res["time"] > 15.0
    dist = np.hypot(res["position_x"] - 20.0, res["position_y"] - radius_m)
    assert np.max(np.abs(dist[late] - abs(radius_m))) < 0.05
    v = res["vehicle_speed"][-1]
    assert res["yaw_rate"][-1] == pytest.approx(v / radius_m, rel=0.01)
    # the accelerometer reads a_y + g phi, and phi = m_s h (a_y + g phi) / K_phi
    a_y = v ** 2 / radius_m
    expected = a_y / (1.0 - VP.sprung_mass_kg * VP.cog_height_m * G_MPS2 / roll_stiffness_npmrad(VP))
    assert res["accel_y"][-1] == pytest.approx(expected, rel=0.02)
    assert np.sign(res["steer_wheel_angle"][-1]) == np.sign(radius_m)


@pytest.mark.parametrize("profile", [SpeedProfile.accelerate(20.0, 50.0), SpeedProfile.brake(60.0),
                                     SpeedProfile((0.0, 5.0, 10.0, 20.0), (30.0, 30.0, 50.0, 45.0), "table")],
                         ids=lambda p: p.name)
def test_speed_profiles_are_followed(profile: SpeedProfile) -> None:
    start = profile.speed_kmh[0]
    res = Simulator(flat_road(), Scenario(speed_kmh=start, duration_s=25.0, speed_profile=profile)).run()
    t = res["time"]
    target_kmh = np.interp(t, profile.time_s, profile.speed_kmh)
    speed_kmh = res["vehicle_speed"] * 3.6
    assert np.max(np.abs(speed_kmh - target_kmh)) < 0.3  # the feed-forward of the target acceleration
    assert speed_kmh.min() > -0.15  # at the stop the PI (no parking brake) rolls back 3 cm/s at most, briefly
    # distance driven = integral of the target speed (trapezoid: exact on a piecewise-linear table)
    tt = np.concatenate([[0.0], t])
    vv = np.interp(tt, profile.time_s, profile.speed_kmh) / 3.6
    driven = res["position_x"][-1] - (1.0 + VP.cog_to_rear_m)
    assert driven == pytest.approx(np.trapezoid(vv, tt), abs=0.5)
    assert res.metadata["speed_profile"] == profile.name


def test_speed_profile_checks() -> None:
    with pytest.raises(ScenarioError, match="starts at 30 km/h but the car starts at 20"):
        Scenario(speed_kmh=20.0, speed_profile=SpeedProfile((0.0, 1.0), (30.0, 30.0)))
    with pytest.raises(ScenarioError, match="start at 0 s"):
        SpeedProfile((1.0, 2.0), (30.0, 30.0))
    with pytest.raises(ScenarioError, match="must exceed"):
        SpeedProfile.accelerate(50.0, 40.0)
    p = SpeedProfile.brake(72.0, rate_mps2=4.0)  # 20 m/s at 4 m/s^2: 5 s, after the 2 s hold
    assert p.time_s == (0.0, 2.0, 7.0) and p.target_accel_mps2(3.0) == pytest.approx(-4.0)
    assert p.target_accel_mps2(7.5) == 0.0 and Scenario(speed_kmh=20.0).max_speed_kmh == 20.0
    assert Scenario(speed_kmh=20.0, speed_profile=SpeedProfile.accelerate(20.0)).max_speed_kmh == 50.0
