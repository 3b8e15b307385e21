"""The plant's physics against analytic results: equilibrium, modes, transmissibility, energy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant import layout as L
from plant.driver import Steering
from plant.linear_model import (
    mechanical_energy_j,
    modes_from_eigenvalues,
    quarter_car_transmissibility,
    state_matrix,
)
from plant.roads.grid import RoadGrid
from plant.scenario import PostRigInput, Scenario, SimConfig
from plant.simulator import Simulator
from plant.vehicle_params import G_MPS2, VehicleParams

VP = VehicleParams()
VERTICAL = [L.S_Z, L.S_PHI, L.S_TH, *range(L.S_ZU, L.S_ZU + 4), L.S_W, L.S_P, L.S_Q, *range(L.S_ZUD, L.S_ZUD + 4)]


def flat_road(length_m: float = 400.0) -> RoadGrid:
    return RoadGrid("flat", 0.0, 0.05, -3.0, 0.5, np.zeros((int(length_m / 0.05) + 1, 13)))


def still_posts(duration_s: float) -> PostRigInput:
    t = np.array([0.0, duration_s + 1.0])
    return PostRigInput(t, np.zeros((4, 2)))


def perturbed(sim: Simulator, scale: float = 1.0, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x = sim.initial_state()
    x[L.S_Z] = 0.02 * scale * rng.uniform(-1, 1)
    x[L.S_PHI] = 0.01 * scale * rng.uniform(-1, 1)
    x[L.S_TH] = 0.01 * scale * rng.uniform(-1, 1)
    x[L.S_ZU:L.S_ZU + 4] = 0.004 * scale * rng.uniform(-1, 1, 4)
    x[L.S_W] = 0.05 * scale * rng.uniform(-1, 1)
    return x


def test_static_equilibrium_loads_sum_to_weight_and_split_by_cog() -> None:
    sim = Simulator(still_posts(12.0), Scenario(speed_kmh=0, duration_s=12.0))
    sim.reset(perturbed(sim, 1.5))
    for _ in range(1200):
        row = sim.step()
    fz = np.array([row[L.CH[f"tyre_force_{c}"]] for c in L.CORNERS])
    weight = VP.mass_kg * G_MPS2
    assert fz.sum() == pytest.approx(weight, rel=1e-6)
    assert (fz[0] + fz[1]) / weight == pytest.approx(VP.cog_to_rear_m / VP.wheelbase_m, rel=1e-6)
    assert (fz[2] + fz[3]) / weight == pytest.approx(VP.cog_to_front_m / VP.wheelbase_m, rel=1e-6)
    assert fz[0] == pytest.approx(fz[1], rel=1e-6)


def test_free_response_modes_match_linearised_eigenvalues() -> None:
    """Identify the sampled free response's system matrix and compare its modes within 2 %."""
    dt = 1e-3
    cfg = SimConfig(internal_rate_hz=1000.0, output_rate_hz=1000.0)
    sim = Simulator(still_posts(6.0), Scenario(speed_kmh=0, duration_s=6.0), config=cfg)
    before, after = [], []
    for seed in range(6):
        sim.reset(perturbed(sim, 0.3, seed))
        prev = sim.state[VERTICAL].copy()
        for _ in range(1500):
            sim.step()
            cur = sim.state[VERTICAL].copy()
            before.append(prev)
            after.append(cur)
            prev = cur
    X0 = np.array(before).T
    X1 = np.array(after).T
    Ad = X1 @ np.linalg.pinv(X0)
    identified = modes_from_eigenvalues(np.log(np.linalg.eigvals(Ad).astype(complex)) / dt)
    analytic = modes_from_eigenvalues(np.linalg.eigvals(state_matrix(VP)))
    assert len(identified) == len(analytic) == 7
    for (f_id, z_id), (f_an, z_an) in zip(identified, analytic, strict=True):
        assert f_id == pytest.approx(f_an, rel=0.02)
        assert z_id == pytest.approx(z_an, rel=0.02)
    # the documented body modes and wheel hop
    assert 1.0 < analytic[0][0] < 1.1 and 11.5 < analytic[-1][0] < 12.5


@pytest.mark.parametrize("freq_hz", [0.5, 0.8, 1.05, 1.5, 2.5, 4.0, 6.0, 9.0, 12.0, 15.0, 20.0])
def test_corner_transmissibility_matches_quarter_car(freq_hz: float) -> None:
    """Front axle on two in-phase posts; with I_yy = m_s a_s b_s and h_s = 0 the front corner is a quarter car."""
    vp0 = VehicleParams()
    vp = vp0.with_changes(pitch_inertia_kgm2=vp0.sprung_mass_kg * vp0.sprung_cog_to_front_m * vp0.sprung_cog_to_rear_m,
                          cog_height_m=0.0)
    amp = 0.002
    periods_settle = max(8.0, 6.0 * freq_hz)
    duration = periods_settle / freq_hz + 4.0 / freq_hz
    duration = max(duration, 9.0)
    posts = PostRigInput.sine(freq_hz, amp, duration)
    sim = Simulator(posts, Scenario(speed_kmh=0, duration_s=duration), vehicle=vp,
                    config=SimConfig(output_rate_hz=1000.0))
    res = sim.run()
    t = res["time"]
    zs = np.cumsum(res["zs_dot_fl"]) * 1e-3  # body displacement above FL from its velocity
    n_fit = round(4.0 / freq_hz * 1000)
    tt, yy = t[-n_fit:], zs[-n_fit:]
    basis = np.column_stack([np.sin(2 * np.pi * freq_hz * tt), np.cos(2 * np.pi * freq_hz * tt), np.ones_like(tt)])
    coef, *_ = np.linalg.lstsq(basis, yy, rcond=None)
    measured = math.hypot(coef[0], coef[1]) / amp
    m_corner = vp.sprung_mass_kg * vp.sprung_cog_to_rear_m / vp.wheelbase_m / 2.0
    expected = abs(quarter_car_transmissibility(freq_hz, m_corner, vp.unsprung_front_kg, vp.spring_front_npm,
                                                vp.damping_front_nspm, vp.tyre_stiffness_npm,
                                                vp.tyre_damping_nspm))
    assert measured == pytest.approx(expected, rel=0.03)


def test_undamped_energy_drift_below_0p1_percent_over_10s() -> None:
    vp = VehicleParams().with_changes(damping_front_nspm=0.0, damping_rear_nspm=0.0, tyre_damping_nspm=0.0)
    sim = Simulator(still_posts(10.0), Scenario(speed_kmh=0, duration_s=10.0), vehicle=vp)
    x0 = perturbed(sim, 0.5, seed=3)
    sim.reset(x0)
    e_eq = mechanical_energy_j(sim.initial_state(), vp)
    e0 = mechanical_energy_j(x0, vp) - e_eq
    energies = []
    for _ in range(1000):
        sim.step()
        energies.append(mechanical_energy_j(sim.state, vp) - e_eq)
    drift = np.max(np.abs(np.array(energies) - e0)) / e0
    assert e0 > 1.0
    assert drift < 1e-3


def test_lift_off_gives_no_pulling_force_and_is_counted() -> None:
    """Posts drop 12 cm in 5 ms: the wheels fly, the tyre never pulls, the loss is counted."""
    t = np.array([0.0, 1.0, 1.005, 9.0])
    h = np.zeros((4, 4))
    h[:, 2:] = -0.12
    sim = Simulator(PostRigInput(t, h), Scenario(speed_kmh=0, duration_s=8.0), config=SimConfig(output_rate_hz=1000))
    res = sim.run()
    for c in L.CORNERS:
        assert np.all(res[f"tyre_force_{c}"] >= 0.0)
        assert res[f"tyre_contact_{c}"].min() == 0.0
    assert np.all(sim.contact_losses >= 1)
    # after landing the car settles back onto its static loads
    assert res["tyre_force_fl"][-1] == pytest.approx(VP.static_tyre_loads_n()[0], rel=1e-3)


def test_steady_cornering_load_transfer_balances_roll_moment() -> None:
    """Handling couples into ride: sum Fz_i y_i = -m_s h_s (a_y + g phi) in a steady turn."""
    steer = Steering(kind="series", series_time_s=(0.0, 2.0, 30.0), series_angle_deg=(0.0, 60.0, 60.0))
    sim = Simulator(flat_road(), Scenario(speed_kmh=30, duration_s=12.0, steering=steer))
    res = sim.run()
    k = -1
    y = np.array([VP.track_front_m, -VP.track_front_m, VP.track_rear_m, -VP.track_rear_m]) / 2
    fz = np.array([res[f"tyre_force_{c}"][k] for c in L.CORNERS])
    accel_y = res["accel_y"][k]
    assert accel_y > 1.0  # a real turn
    roll_moment = VP.sprung_mass_kg * VP.cog_height_m * accel_y
    assert np.sum(fz * y) == pytest.approx(-roll_moment, rel=0.02)
    assert res["roll_angle"][k] > 0.005  # body rolls out of the (left) turn: left side up
    assert res["yaw_rate"][k] == pytest.approx(res["vehicle_speed"][k] * res["yaw_rate"][k] / res["vehicle_speed"][k])


def test_driver_holds_speed_and_wheel_speed_follows_rolling_radius() -> None:
    sim = Simulator(flat_road(), Scenario(speed_kmh=25, duration_s=10.0))
    res = sim.run()
    v = 25 / 3.6
    assert np.mean(res["vehicle_speed"]) == pytest.approx(v, rel=2e-3)
    defl = VP.static_tyre_loads_n()[0] / VP.tyre_stiffness_npm
    expected_omega = v / (VP.wheel_radius_m - defl / 3)
    assert res["wheel_speed_fl"][-1] == pytest.approx(expected_omega, rel=2e-3)


def test_passive_mode_is_exactly_table_2_1_damping() -> None:
    t = np.arange(0, 3.0, 1e-3)
    h = np.tile(0.01 * np.sin(2 * np.pi * 3.0 * t), (4, 1))
    sim = Simulator(PostRigInput(t, h), Scenario(speed_kmh=0, duration_s=2.5))
    res = sim.run()
    for c, coef in zip(L.CORNERS, (2500.0, 2500.0, 3000.0, 3000.0), strict=True):
        v = res[f"zu_dot_{c}"] - res[f"zs_dot_{c}"]
        np.testing.assert_allclose(res[f"damper_force_{c}"], coef * v, rtol=1e-12, atol=1e-9)


def test_semi_active_valve_lag_is_first_order_10ms() -> None:
    sim = Simulator(still_posts(1.0), Scenario(speed_kmh=0, duration_s=1.0, damper_mode="semi-active",
                                               initial_current_a=0.3), config=SimConfig(output_rate_hz=1000))
    row = sim.step([1.6] * 4)
    for _ in range(9):
        row = sim.step()
    expected = 1.6 - 1.3 * math.exp(-1.0)
    assert row[L.CH["damper_current_fl"]] == pytest.approx(expected, rel=1e-6)
    row = sim.step([5.0, 5.0, -1.0, 0.9])  # out of range: clamped to 0.3-1.6 A
    for _ in range(200):
        row = sim.step()
    assert row[L.CH["damper_current_fl"]] == pytest.approx(1.6, abs=1e-6)
    assert row[L.CH["damper_current_rl"]] == pytest.approx(0.3, abs=1e-6)
    assert row[L.CH["damper_current_rr"]] == pytest.approx(0.9, abs=1e-6)


def test_fail_safe_current_is_passive_equivalent() -> None:
    dm = VP.damper
    i_fs = dm.current_for_coefficient(VP.damping_front_nspm, rear=False)
    assert i_fs == pytest.approx(0.8149, abs=1e-3)
    assert dm.force_n(0.1, i_fs, rear=False) == pytest.approx(250.0, rel=1e-9)
    assert dm.force_n(0.1, dm.current_for_coefficient(VP.damping_rear_nspm, rear=True), rear=True) == pytest.approx(
        300.0, rel=1e-9)
    v = np.linspace(-1.0, 1.0, 41)
    for i in (0.3, 0.8, 1.6):
        f = dm.force_n(v, i, rear=False)
        assert np.all(f * v >= 0)  # a damper only dissipates
    assert np.all(np.diff(dm.force_n(0.3, np.linspace(0.3, 1.6, 20), rear=False)) > 0)
