"""Warming the ECU's path before a periodic cycle: when it is scheduled, and that it changes nothing it sends."""

from __future__ import annotations

import threading
from pathlib import Path

import can
import numpy as np
import onnx
import pytest

from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.cycle_warmup import MEASURED_LEAD_S, WARM_LEAD_S, next_warm_at
from ecu.node import EcuNode
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor
from plant.can_node import PlantNode
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.comfort.tuned import load_tuned
from tests.collector_bus import CollectorBus
from tests.onnx_factory import wheel_speed_model

CONTRACT = load_contract()


def test_warming_is_scheduled_only_between_periodic_cycles() -> None:
    assert next_warm_at(5.0, 0.010, 0.010, 0.001) == pytest.approx(5.009)
    assert next_warm_at(5.0, 0.0051, 0.010, 0.001) == pytest.approx(5.009)  # a late-then-early pair still counts
    assert next_warm_at(5.0, 0.0012, 0.010, 0.001) is None  # lock-step at 8x real time: nothing goes cold
    assert next_warm_at(5.0, None, 0.010, 0.001) is None  # the first cycle: no period seen yet
    assert next_warm_at(5.0, 0.010, 0.010, 0.0) is None  # --warm-lead-ms 0
    assert next_warm_at(5.0, 0.010, 0.010, 0.010) is None  # no time left before the cycle


def _closed_loop(warm: bool, steps: int = 400) -> tuple[list[bytes], dict]:
    """Every frame the ECU sent over ``steps`` cycles of cleats at 20 km/h (shipped sensor, tuned law),
    warming before and after every cycle when ``warm``; and its summary without the warm-up count."""
    law = "mixed-sh-add"
    core = EcuCore(VirtualSensor.load(SHIPPED_MODEL), law, load_tuned().params(law, "comfort"))
    plant_bus, ecu_bus = CollectorBus(), CollectorBus()
    ecu = EcuNode(core, ecu_bus, CONTRACT, warm_lead_s=MEASURED_LEAD_S)  # keeps what its warm-up replays
    sim = Simulator(make_road("cleats", length_m=road_length_for(20.0, steps / 100 + 1)),
                    Scenario(speed_kmh=20.0, duration_s=steps / 100 + 1, damper_mode="semi-active"))
    plant = PlantNode(sim, plant_bus, CONTRACT, keep_rows=False)
    sent: list[bytes] = []
    for k in range(steps):
        row = plant._step()
        plant_bus.sent.clear()
        plant._publish(row, k)
        for msg in plant_bus.sent:
            if warm:
                ecu.warm()
            ecu.handle(msg)
        for msg in ecu_bus.sent:
            sent.append(msg.arbitration_id.to_bytes(2, "big") + bytes(msg.data))
            cmd = plant._command(msg)
            if cmd is not None:
                plant._apply(cmd[0], cmd[1])
        ecu_bus.sent.clear()
    # wall-clock figures aside: the latencies, the longest cycle, and the overruns (a cycle over its 10 ms budget on
    # a loaded machine sets OVERRUN in one run and not in the other)
    summary = {k: v for k, v in ecu.stats.summary().items()
               if k not in ("warmups", "overruns") and not k.startswith(("input_to_command", "cycle_time"))}
    summary["fault_cycles"] = {k: v for k, v in summary["fault_cycles"].items() if k != "OVERRUN"}
    assert ecu.stats.warmups == (9 * steps if warm else 0)
    return sent, summary


def test_warming_changes_no_frame_the_ecu_sends() -> None:
    """Closed loop with the shipped (windowed, filter-reading, preview) sensor and the comfort law: every frame
    of the status' compute time aside is the same bit for bit, warmed before every frame or never."""
    cold, cold_stats = _closed_loop(warm=False)
    warm, warm_stats = _closed_loop(warm=True)
    assert len(cold) == len(warm) == 3 * 400
    status_id = CONTRACT.by_name("ECU_STATUS").frame_id.to_bytes(2, "big")
    differ = [i for i, (a, b) in enumerate(zip(cold, warm, strict=True)) if a != b]
    # only ECU_STATUS carries a measured figure (its cycle_time_max), which is wall-clock and may differ
    assert all(cold[i][:2] == status_id for i in differ)
    assert [f for f in cold if f[:2] != status_id] == [f for f in warm if f[:2] != status_id]
    assert cold_stats == warm_stats


def _gru_model(path: Path, hidden: int = 8) -> Path:
    from rig.sensor.recurrent import GRU_INPUTS, GruWeights, gru_to_onnx

    rng = np.random.default_rng(5)
    f = len(GRU_INPUTS)
    w = GruWeights(np.zeros(f), np.ones(f), rng.normal(0, 0.3, (3 * hidden, f)),
                   rng.normal(0, 0.3, (3 * hidden, hidden)), np.zeros(3 * hidden), np.zeros(3 * hidden),
                   rng.normal(0, 0.3, (4, hidden)), np.zeros(4), 0, 0.0)
    onnx.save(gru_to_onnx(w, GRU_INPUTS, {}), str(path))
    return path


def test_warming_a_recurrent_sensor_leaves_its_state_alone(tmp_path: Path) -> None:
    sensor = VirtualSensor.load(_gru_model(tmp_path / "gru.onnx"))
    assert sensor.state_size == 8
    x = np.random.default_rng(1).normal(0, 1, (60, len(sensor.input_names)))
    plain = np.array([sensor.estimate(row).zu_dot for row in x])
    sensor.reset()
    warmed = []
    for row in x:
        sensor.warm()
        warmed.append(sensor.estimate(row).zu_dot)
        sensor.warm()
    np.testing.assert_array_equal(np.array(warmed), plain)


def _run_with_ecu_thread(tmp_path: Path, mode: str, steps: int, lead_s: float = MEASURED_LEAD_S) -> EcuNode:
    plant_bus, ecu_bus = can.Bus(interface="virtual", channel=f"warm-{mode}"), can.Bus(interface="virtual",
                                                                                       channel=f"warm-{mode}")
    ecu = EcuNode(EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state"), ecu_bus,
                  CONTRACT, warm_lead_s=lead_s)
    stop = threading.Event()
    t = threading.Thread(target=ecu.serve, kwargs={"should_stop": stop.is_set, "poll_s": 0.01})
    t.start()
    sim = Simulator(make_road("parallel", length_m=80.0), Scenario(speed_kmh=20.0, duration_s=steps / 100 + 1,
                                                                   damper_mode="semi-active"))
    node = PlantNode(sim, plant_bus, CONTRACT)
    try:
        node.run_realtime(steps) if mode == "realtime" else node.run_lockstep(steps)
    finally:
        stop.set()
        t.join()
        plant_bus.shutdown()
        ecu_bus.shutdown()
    return ecu


def test_a_real_time_ecu_warms_before_its_cycles_and_a_lockstep_one_does_not(tmp_path: Path) -> None:
    rt = _run_with_ecu_thread(tmp_path, "realtime", 150)
    assert rt.stats.cycles >= 140
    assert rt.stats.warmups >= 0.5 * rt.stats.cycles  # one before every periodic cycle, unless the frames came first
    ls = _run_with_ecu_thread(tmp_path, "lockstep", 300)
    assert ls.stats.cycles >= 299
    assert ls.stats.warmups <= 0.1 * ls.stats.cycles  # cycles 1-3 ms apart: nothing is scheduled
    assert WARM_LEAD_S == 0.0  # off unless asked for (ecu run --warm-lead-ms): it delays the plant on 2 cores
    off = _run_with_ecu_thread(tmp_path, "realtime", 100, lead_s=WARM_LEAD_S)
    assert off.stats.cycles >= 90 and off.stats.warmups == 0
