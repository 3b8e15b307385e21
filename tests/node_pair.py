"""Plant and ECU nodes in one process on any python-can bus pair, for the interface matrix tests."""

from __future__ import annotations

import sys
import threading
from dataclasses import replace
from pathlib import Path

import can
import numpy as np

from dbc.contract import load_contract
from ecu.calibration import EcuCalibration
from ecu.core import EcuCore
from ecu.node import EcuNode
from ecu.virtual_sensor import VirtualSensor
from plant.answer_spin import AnswerSpin
from plant.can_node import PlantNode
from plant.roads.registry import make_road
from plant.scenario import Scenario, SimConfig
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop

STEPS = 150


def _sim(rate_hz: float) -> Simulator:
    return Simulator(make_road("cleats", length_m=60.0),
                     Scenario(speed_kmh=20.0, duration_s=STEPS / rate_hz, damper_mode="semi-active"),
                     config=SimConfig(output_rate_hz=rate_hz))


def _core(model: Path, controller: str, rate_hz: float) -> EcuCore:
    return EcuCore(VirtualSensor.load(model), controller, cal=replace(EcuCalibration(), cycle_s=1.0 / rate_hz))


def run_lockstep_pair(plant: PlantNode, ecu: EcuNode, steps: int) -> None:
    """The ECU serving in a thread while the plant runs ``steps`` lock-step steps; the ECU stopped after."""
    stop = threading.Event()
    thread = threading.Thread(target=ecu.serve, kwargs={"should_stop": stop.is_set, "poll_s": 0.02})
    thread.start()
    try:
        plant.run_lockstep(steps)
    finally:
        stop.set()
        thread.join()


def lockstep_difference(plant_bus: can.BusABC, ecu_bus: can.BusABC, model: Path,
                        controller: str = "skyhook-2state", dbc: Path | None = None,
                        answer_spin: AnswerSpin | None = None) -> float:
    """Max |az_cog(bus) - az_cog(in-process)| of a lock-step run over the given buses (on ``dbc``'s contract);
    ``answer_spin``: the plant polls for the ECU's answers as ``plant run`` does."""
    contract = load_contract(dbc) if dbc else load_contract()
    rate = contract.cycle_rate_hz
    ecu = EcuNode(_core(model, controller, rate), ecu_bus, contract)
    plant = PlantNode(_sim(rate), plant_bus, contract, answer_timeout_s=10.0, answer_spin=answer_spin)
    run_lockstep_pair(plant, ecu, STEPS)
    ref = run_closed_loop(_sim(rate), _core(model, controller, rate), contract, STEPS)
    return float(np.max(np.abs(plant.record()["az_cog"] - ref["az_cog"])))


if __name__ == "__main__":  # used inside a private network namespace for udp_multicast
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    from can.interfaces.udp_multicast import UdpMulticastBus

    a = can.Bus(interface="udp_multicast", channel=UdpMulticastBus.DEFAULT_GROUP_IPv4)
    b = can.Bus(interface="udp_multicast", channel=UdpMulticastBus.DEFAULT_GROUP_IPv4)
    try:
        print(lockstep_difference(a, b, Path(sys.argv[1]), dbc=Path(sys.argv[2]) if len(sys.argv) > 2 else None))
    finally:
        a.shutdown()
        b.shutdown()
