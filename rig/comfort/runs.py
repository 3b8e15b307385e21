"""Closed-loop runs of the comfort evaluation (thesis ch. 4): one road, one speed, one controller.

The passive reference is the plant's exact Table 2.1 linear damping. Every
other system is the semi-active car with the ECU in the loop, in-process with
the bus's quantization (:func:`rig.bench.closed_loop.run_closed_loop`) or over the bus
in lock-step (the same numbers, by construction and by test). Straight line,
constant speed; the first 10 s (the flat lead-in) are simulated but not
evaluated, then a 20 s window is scored.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from dbc.contract import load_contract
from ecu.calibration import EcuCalibration
from ecu.core import EcuCore
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sensor_errors import SensorErrors
from plant.sim_result import SimResult
from plant.simulator import Simulator
from plant.vehicle_params import VehicleParams
from rig.bench.closed_loop import run_closed_loop

LEAD_S = 10.0
WINDOW_S = 20.0


@dataclass(frozen=True)
class System:
    """A suspension system under test: passive, or a control law with its sensor source."""

    name: str
    controller: str = "passive"
    oracle: bool = False
    params: Mapping[str, float] = field(default_factory=dict)
    guard: bool = True
    """The ECU's out-of-domain guard (ecu/domain_guard.py); off for chapter 4's reproduction, as in the thesis."""
    plant_passive: bool = False
    """True: the plant's own Table 2.1 linear dampers (the reference); no ECU."""
    constant_current_a: float | None = None
    """A number: the semi-active dampers held at this current, no ECU (the passive-equivalent and
    best-constant references: the same hardware as every law, without control)."""


def passive_equivalent() -> System:
    """The semi-active damper at its passive-equivalent current (0.815 A): the fair reference."""
    return System("passive-equivalent", constant_current_a=VehicleParams().passive_equivalent_current_a)


def default_systems(params: Mapping[str, float] | None = None) -> list[System]:
    """Chapter 4's systems: passive reference, the proposed system, its oracle twin and the other laws (all with
    the sensor), without the out-of-domain guard, as the thesis ran them. Why: the thesis network was trained on
    the passive car, so the guard's damper-policy check would hold it at passive-equivalent under every law."""
    p = dict(params or {})
    return [
        System("passive", plant_passive=True),
        System("proposed", "skyhook-linear", params=p, guard=False),
        System("oracle-skyhook", "skyhook-linear", oracle=True, params=p),
        System("skyhook-2state", "skyhook-2state", guard=False),
        System("add", "add", guard=False),
        System("groundhook", "groundhook", guard=False),
        System("hybrid", "hybrid", guard=False),
        System("mixed-sh-add", "mixed-sh-add", guard=False),
    ]


def simulate(system: System, road_name: str, speed_kmh: float, model: str | Path = SHIPPED_MODEL,
             duration_s: float = LEAD_S + WINDOW_S, sensor_errors: SensorErrors | None = None,
             cal: EcuCalibration | None = None) -> SimResult:
    """The whole run (lead plus window) of one system; score ``.window(LEAD_S)`` of it.

    ``sensor_errors``: the plant's sensor channels carry these errors (plant/sensor_errors.py), so the ECU
    sees them; the truth the run is scored on does not. Runs without an ECU are unchanged by them.
    """
    road = make_road(road_name, length_m=road_length_for(speed_kmh, duration_s))
    if system.plant_passive:
        return Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s), sensor_errors=sensor_errors).run()
    if system.constant_current_a is not None:
        return Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active",
                                        initial_current_a=system.constant_current_a),
                         sensor_errors=sensor_errors).run()
    sim = Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active"),
                    sensor_errors=sensor_errors)
    sensor = VirtualSensor.load(model)
    core = EcuCore(sensor, system.controller, system.params, cal, oracle=system.oracle, guard=system.guard)
    return run_closed_loop(sim, core, load_contract(), round(duration_s * sim.config.output_rate_hz))
