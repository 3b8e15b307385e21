"""The stuck-signal check on values as the bus carries them (the DBC's grid), from simulated drives.

On the bus a signal that sits still is constant to the raw bit, so the check must tell a stuck sensor
from a signal that the road has not reached yet. Fault-free drives that tripped it with the axle
partner alone and no onset allowance (each cost the car 10 cycles of FAILSAFE and 10 of DEGRADED):
the held-out bump at 20 km/h (pitch rate at every bump's onset), the one-sided pothole at 50 km/h
(the left wheels' speeds while the right ones moved), the angled corrugations at 30 km/h.
"""

from __future__ import annotations

import numpy as np
import pytest

from dbc.codec import quantize
from dbc.contract import load_contract
from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.plausibility import SignalPlausibility
from plant.can_frames import NodeFlags, message_values, plant_messages
from plant.layout import CHANNELS
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator


def bus_values(road: str, speed_kmh: float, duration_s: float) -> list[dict[str, float]]:
    """Each output period's input signals as the ECU decodes them (clamped, on the DBC's grid)."""
    contract = load_contract()
    sim = Simulator(make_road(road, length_m=road_length_for(speed_kmh, duration_s)),
                    Scenario(speed_kmh=speed_kmh, duration_s=duration_s))
    result = sim.run()
    rows = np.column_stack([result[c] for c in CHANNELS])
    out = []
    for k, row in enumerate(rows):
        flags = NodeFlags(step=k, sim_time_s=k * 0.01, damper_failsafe=False, failsafe_events=0)
        signals: dict[str, float] = {}
        for spec in plant_messages(contract):
            values, _ = message_values(spec, row, flags)
            signals.update(quantize(spec, values))
        out.append({n: signals[n] for n in VIRTUAL_SENSOR_INPUTS})
    return out


def flagged(cycles: list[dict[str, float]], stuck: str | None = None, from_cycle: int = 0) -> list[tuple[int, set]]:
    """(cycle, implausible names) wherever the check objects; ``stuck`` frozen from ``from_cycle`` on."""
    chk = SignalPlausibility(tuple(VIRTUAL_SENSOR_INPUTS))
    hits = []
    for k, values in enumerate(cycles):
        if stuck is not None and k >= from_cycle:
            values = {**values, stuck: cycles[from_cycle][stuck]}
        bad = chk.check(values)
        if bad:
            hits.append((k, bad))
    return hits


@pytest.mark.parametrize(("road", "speed_kmh", "duration_s"), [
    ("bump:height_m=0.1,length_m=3.7,spacing_m=60", 20.0, 8.0),  # pitch rate leaves its raw zero late
    ("pothole:depth_m=0.04,side=right,spacing_m=30", 50.0, 4.0),  # the left wheels stay on their raw value
    ("pothole:depth_m=0.04,side=right,spacing_m=30", 10.0, 14.0),  # and the rear meets it a second later
    ("corrugations:angle_deg=20,spacing_m=1.6", 30.0, 4.0),
])
def test_no_stuck_alarm_on_a_fault_free_drive(road: str, speed_kmh: float, duration_s: float) -> None:
    cycles = bus_values(road, speed_kmh, duration_s)
    assert flagged(cycles) == []


@pytest.fixture(scope="module")
def fatigue() -> list[dict[str, float]]:
    return bus_values("fatigue", 20.0, 7.0)


@pytest.mark.parametrize("name", ["wheel_speed_fl", "wheel_speed_rr", "accel_z", "pitch_rate"])
def test_a_signal_stuck_on_a_rough_road_is_found_after_the_window(fatigue, name: str) -> None:
    assert flagged(fatigue) == []  # the same drive, nothing stuck
    freeze = 400  # 4 s: on the rough part of the road
    hits = flagged(fatigue, stuck=name, from_cycle=freeze)
    assert hits, f"{name} frozen from 4 s on was never found"
    first, names = hits[0]
    assert names == {name}
    start = freeze  # the value may have been the same a few cycles before it froze
    while fatigue[start - 1][name] == fatigue[freeze][name]:
        start -= 1
    assert start + 99 <= first <= start + 99 + 20  # the 100-cycle window, at most the onset allowance after it


def test_an_onset_allowance_as_long_as_the_window_is_refused() -> None:
    from ecu.errors import ControllerError
    from ecu.plausibility import PlausibilityConfig

    with pytest.raises(ControllerError, match="onset_cycles < stuck_cycles"):
        PlausibilityConfig(stuck_cycles=50, onset_cycles=50)
