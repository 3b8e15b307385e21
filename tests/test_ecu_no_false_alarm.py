"""The supervision never trips on a healthy car: all twelve thesis scenarios, every cycle ACTIVE, no fault bit.

The shipped sensor is temporal: its first cycles, while its input history fills, are INIT with the
sensor output not yet valid (and only those).
"""

from __future__ import annotations

import collections

import pytest

from dbc.contract import load_contract
from ecu.core import EcuCore, Fault
from ecu.virtual_sensor import VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop
from rig.comfort.matrix import thesis_matrix
from rig.comfort.runs import LEAD_S, SHIPPED_MODEL, WINDOW_S


@pytest.mark.parametrize("entry", thesis_matrix(), ids=lambda e: f"{e.road}-{e.speed_kmh:g}")
def test_fault_free_run_stays_active_without_fault_flags(entry) -> None:
    duration = LEAD_S + WINDOW_S
    sim = Simulator(make_road(entry.road, length_m=road_length_for(entry.speed_kmh, duration)),
                    Scenario(speed_kmh=entry.speed_kmh, duration_s=duration, damper_mode="semi-active"))
    sensor = VirtualSensor.load(SHIPPED_MODEL)
    core = EcuCore(sensor, "skyhook-linear")
    seen: collections.Counter = collections.Counter()
    cycle = core.cycle

    def recording_cycle(signals, faults=0):
        out = cycle(signals, faults)
        seen[(out.state.name, int(out.faults))] += 1
        return out

    core.cycle = recording_cycle  # type: ignore[method-assign]
    run_closed_loop(sim, core, load_contract(), round(duration * 100))
    warm_up = sensor.window - 1
    expected = {("INIT", int(Fault.VS_INVALID)): warm_up} if warm_up else {}
    assert dict(seen) == expected | {("ACTIVE", 0): round(duration * 100) - 1 - warm_up}
