"""Vehicle variants: a payload and a tyre stiffness factor, against hand calculations."""

from __future__ import annotations

import numpy as np
import pytest

from plant import layout as L
from plant.driver import Steering
from plant.errors import ParameterError
from plant.linear_model import modes_from_eigenvalues, state_matrix
from plant.roads.grid import RoadGrid
from plant.scenario import PostRigInput, Scenario
from plant.simulator import Simulator
from plant.vehicle_params import G_MPS2, VehicleParams

VP = VehicleParams()
LOADED = VP.with_payload(300.0)  # at the default position: 2.90 m behind the front axle, 0.90 m up


def flat_road(length_m: float = 400.0) -> RoadGrid:
    return RoadGrid("flat", 0.0, 0.05, -3.0, 0.5, np.zeros((int(length_m / 0.05) + 1, 13)))


def test_payload_moves_the_cog_back_and_up_and_adds_point_mass_inertia() -> None:
    # by hand: m' = 1963.3 + 300; a' = (1963.3 x 1.093 + 300 x 2.90) / 2263.3 = 3015.887 / 2263.3
    assert LOADED.mass_kg == pytest.approx(2263.3)
    assert LOADED.cog_to_front_m == pytest.approx(1.33252, abs=1e-5)
    # sprung: m_s = 1763.3 at a_s = 1.06600, h = 0.70 -> m_s' = 2063.3, a_s' = 1.33266, h' = 1504.31 / 2063.3
    assert LOADED.sprung_mass_kg == pytest.approx(2063.3)
    assert LOADED.sprung_cog_to_front_m == pytest.approx(1.33266, abs=1e-5)
    assert LOADED.cog_height_m == pytest.approx(0.72908, abs=1e-5)
    # parallel axes: I_xx 800 + 1763.3 x 0.02908^2 + 300 x 0.17092^2; I_yy adds the x arms (0.26666, 1.56734);
    # I_zz (whole car) 3800 + 1963.3 x 0.23952^2 + 300 x 1.56748^2
    assert LOADED.roll_inertia_kgm2 == pytest.approx(810.26, abs=0.01)
    assert LOADED.pitch_inertia_kgm2 == pytest.approx(3872.6, abs=0.1)
    assert LOADED.yaw_inertia_kgm2 == pytest.approx(4649.7, abs=0.1)
    assert VP.with_payload(0.0) is VP and VP.with_tyre_stiffness_factor(1.0) is VP
    with pytest.raises(ParameterError, match="payload"):
        VP.with_payload(-1.0)
    with pytest.raises(ParameterError, match="wheelbase"):
        VP.with_payload(3000.0, x_from_front_axle_m=4.5)
    with pytest.raises(ParameterError, match="tyre stiffness factor"):
        VP.with_tyre_stiffness_factor(0.0)


def test_loaded_car_static_loads_sum_to_weight_and_split_by_the_new_cog() -> None:
    posts = PostRigInput(np.array([0.0, 13.0]), np.zeros((4, 2)))
    sim = Simulator(posts, Scenario(speed_kmh=0, duration_s=12.0), vehicle=LOADED)
    x = sim.initial_state()
    x[L.S_Z], x[L.S_TH], x[L.S_PHI] = 0.02, -0.01, 0.005  # start away from equilibrium
    sim.reset(x)
    for _ in range(1200):
        row = sim.step()
    fz = np.array([row[L.CH[f"tyre_force_{c}"]] for c in L.CORNERS])
    weight = 2263.3 * G_MPS2
    assert fz.sum() == pytest.approx(weight, rel=1e-6)
    # front share b' / L = (2.662 - 1.33252) / 2.662 = 0.49943 (unloaded: 0.58941)
    assert (fz[0] + fz[1]) / weight == pytest.approx(0.49943, abs=1e-4)
    assert (fz[2] + fz[3]) / weight == pytest.approx(0.50057, abs=1e-4)
    assert fz[0] == pytest.approx(fz[1], rel=1e-6)


def test_loaded_car_lateral_load_transfer_matches_hand_calculation() -> None:
    """Steady 40 m circle at 30 km/h; roll axis at the ground, springs in series with tyres, no anti-roll bars.

    K_phi = (k_f kt / (k_f + kt) + k_r kt / (k_r + kt)) T^2 / 2 = (22881.4 + 27000) x 1.62^2 / 2 = 65454.6 N m/rad;
    the accelerometer reads a_y + g phi, phi = m_s' h' (a_y + g phi) / K_phi, so
    accel_y = a_y / (1 - m_s' h' g / K_phi) = a_y / (1 - 2063.3 x 0.72908 x 9.80665 / 65454.6) = a_y / 0.77462;
    sum y_i Fz_i = -m_s' h' accel_y, and the front axle takes k_f,eq / (k_f,eq + k_r,eq) = 0.45871 of it.
    """
    res = Simulator(flat_road(), Scenario(speed_kmh=30.0, duration_s=20.0, steering=Steering(kind="circle")),
                    vehicle=LOADED).run()
    k = -1
    v = res["vehicle_speed"][k]
    r = np.hypot(res["position_x"][k] - 20.0, res["position_y"][k] - 40.0)
    accel_y = res["accel_y"][k]
    assert accel_y == pytest.approx(v ** 2 / r / 0.77462, rel=0.01)  # 1.736 / 0.7746 = 2.24 m/s^2
    ms_h = 2063.3 * 0.72908
    fz = np.array([res[f"tyre_force_{c}"][k] for c in L.CORNERS])
    y = np.array([1, -1, 1, -1]) * 1.62 / 2
    assert np.sum(fz * y) == pytest.approx(-ms_h * accel_y, rel=0.02)
    front_transfer = (fz[1] - fz[0]) * 1.62 / 2
    rear_transfer = (fz[3] - fz[2]) * 1.62 / 2
    assert front_transfer / (front_transfer + rear_transfer) == pytest.approx(0.45871, abs=0.01)
    assert res["roll_angle"][k] == pytest.approx(ms_h * accel_y / 65454.6, rel=0.02)
    # the static loads under the turn are the loaded car's
    assert fz.sum() == pytest.approx(2263.3 * G_MPS2, rel=1e-3)


def test_tyre_stiffness_factor_scales_deflection_rolling_radius_and_wheel_hop() -> None:
    soft = VP.with_tyre_stiffness_factor(0.8)
    assert soft.tyre_stiffness_npm == pytest.approx(216_000.0)
    assert soft.static_tyre_loads_n() == VP.static_tyre_loads_n()
    res = Simulator(flat_road(), Scenario(speed_kmh=25.0, duration_s=5.0), vehicle=soft).run()
    v = 25.0 / 3.6
    defl = soft.static_tyre_loads_n()[0] / 216_000.0  # 26.7 mm instead of 21.4 mm
    assert res["wheel_speed_fl"][-1] == pytest.approx(v / (soft.wheel_radius_m - defl / 3.0), rel=2e-3)
    # wheel hop sqrt((k + kt) / m_u): the rear's falls by sqrt(246 / 300) = 0.9055
    hop = modes_from_eigenvalues(np.linalg.eigvals(state_matrix(VP)))[-1][0]
    hop_soft = modes_from_eigenvalues(np.linalg.eigvals(state_matrix(soft)))[-1][0]
    assert hop_soft / hop == pytest.approx(np.sqrt(246_000.0 / 300_000.0), rel=0.01)
