"""The central check: plant and ECU as separate processes over the loopback hub, in lock-step,
give the same az_cog trace as the in-process closed loop with the same CAN quantization."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.virtual_sensor import VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sim_result import read_parquet
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop
from rig.bench.run import BenchOptions, run_bench

DURATION_S = 6.0
SPEED_KMH = 20.0


def in_process(controller: str, model: Path) -> np.ndarray:
    road = make_road("cleats", length_m=road_length_for(SPEED_KMH, DURATION_S))  # as `plant run` sizes it
    sim = Simulator(road, Scenario(speed_kmh=SPEED_KMH, duration_s=DURATION_S, damper_mode="semi-active"))
    res = run_closed_loop(sim, EcuCore(VirtualSensor.load(model), controller), load_contract(),
                          round(DURATION_S * 100))
    return res["az_cog"], res["damper_current_fl"]


@pytest.mark.parametrize("controller", ["passive", "skyhook-2state"])
def test_lockstep_over_hub_equals_in_process_loop(tmp_path: Path, vs_model: Path, controller: str) -> None:
    record = tmp_path / "plant.parquet"
    outcome = run_bench(BenchOptions(road="cleats", speed_kmh=SPEED_KMH, duration_s=DURATION_S, mode="lockstep",
                                     controller=controller, model=str(vs_model), record=str(record),
                                     log=str(tmp_path / "run.log")))
    assert outcome.ok, outcome
    over_bus = read_parquet(record)
    az_ref, i_ref = in_process(controller, vs_model)
    assert len(over_bus) == az_ref.size == 600
    assert np.max(np.abs(over_bus["az_cog"] - az_ref)) <= 1e-9
    np.testing.assert_array_equal(over_bus["damper_current_fl"], i_ref)
    if controller == "skyhook-2state":  # the feedback really switches the dampers
        assert np.ptp(i_ref[100:]) > 1.0
