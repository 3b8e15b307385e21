"""Same inputs, bit-identical outputs: across runs, across run() and step(), through Parquet."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from plant import layout as L
from plant.driver import Steering
from plant.roads.registry import make_road
from plant.scenario import Scenario
from plant.sensor_errors import ChannelError, SensorErrors
from plant.sim_result import read_parquet
from plant.simulator import Simulator

ROAD = make_road("fatigue", length_m=80.0)
SCEN = Scenario(speed_kmh=20.0, duration_s=6.0, steering=Steering(kind="sine"))


def test_two_runs_are_bit_identical() -> None:
    a = Simulator(ROAD, SCEN).run()
    b = Simulator(ROAD, SCEN).run()
    for name in a.names:
        assert np.array_equal(a[name], b[name]), name


def test_step_loop_equals_offline_run() -> None:
    offline = Simulator(ROAD, SCEN).run()
    sim = Simulator(ROAD, SCEN)
    rows = np.array([sim.step() for _ in range(len(offline))])
    for i, name in enumerate(L.CHANNELS):
        assert np.array_equal(rows[:, i], offline[name]), name


def test_semi_active_step_with_currents_is_reproducible() -> None:
    scen = Scenario(speed_kmh=20.0, duration_s=3.0, damper_mode="semi-active")
    runs = []
    for _ in range(2):
        sim = Simulator(ROAD, scen)
        rows = []
        for k in range(300):
            rows.append(sim.step([0.3 + 1.3 * ((k // 7) % 2)] * 4))
        runs.append(np.array(rows))
    assert np.array_equal(runs[0], runs[1])
    passive = Simulator(ROAD, Scenario(speed_kmh=20.0, duration_s=3.0)).run()
    assert not np.allclose(runs[0][:, L.CH["az_cog"]], passive["az_cog"])  # the currents do act


def test_parquet_round_trip_is_exact(tmp_path: Path) -> None:
    res = Simulator(ROAD, SCEN).run()
    back = read_parquet(res.to_parquet(tmp_path / "r.parquet"))
    assert back.names == res.names
    for name in res.names:
        assert np.array_equal(back[name], res[name])


def test_sensor_errors_are_seeded_and_leave_truth_alone() -> None:
    errs = SensorErrors({"accel_z": ChannelError(noise_std=0.05, bias=0.1, lsb=0.01)}, seed=7)
    clean = Simulator(ROAD, SCEN).run()
    a = Simulator(ROAD, SCEN, sensor_errors=errs).run()
    b = Simulator(ROAD, SCEN, sensor_errors=errs).run()
    assert np.array_equal(a["accel_z"], b["accel_z"])
    resid = a["accel_z"] - clean["accel_z"]
    assert abs(np.mean(resid) - 0.1) < 0.01 and 0.04 < np.std(resid) < 0.06
    assert np.allclose(np.round(a["accel_z"] / 0.01) * 0.01, a["accel_z"])
    assert np.array_equal(a["az_cog"], clean["az_cog"])
