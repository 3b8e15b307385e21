"""The ECU's own latency histogram: percentiles against numpy's, and the figure in a running node's summary."""

from __future__ import annotations

from pathlib import Path

import can
import numpy as np

from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.cycle_latency import HISTOGRAM_SPAN_US, LatencyHistogram
from ecu.node import EcuNode
from ecu.virtual_sensor import VirtualSensor
from plant.can_node import PlantNode
from plant.roads.registry import make_road
from plant.scenario import Scenario
from plant.simulator import Simulator
from tests.node_pair import run_lockstep_pair
from tests.onnx_factory import wheel_speed_model


def test_percentiles_match_numpy_to_the_bin() -> None:
    rng = np.random.default_rng(3)
    lat_ns = rng.lognormal(np.log(200e3), 0.5, 5000).astype(np.int64)
    h = LatencyHistogram()
    for x in lat_ns:
        h.add(int(x))
    us = lat_ns / 1000.0
    for q in (50, 99, 99.9):
        # the upper edge of the bin holding numpy's (lower) percentile: never below it, at most 1 us above
        ref = float(np.percentile(us, q, method="inverted_cdf"))
        assert ref <= h.percentile_us(q) <= ref + 1.0, q
    assert h.total == 5000
    assert h.summary("x")["x_max_us"] == round(lat_ns.max() / 1000.0, 1)


def test_latencies_beyond_the_span_count_and_report_the_max() -> None:
    h = LatencyHistogram()
    for _ in range(98):
        h.add(100_000)  # 100 us
    h.add(HISTOGRAM_SPAN_US * 1000 + 5_000)
    h.add(HISTOGRAM_SPAN_US * 2000)
    assert h.beyond == 2 and h.total == 100
    assert h.percentile_us(50) == 101.0
    assert h.percentile_us(99.5) == HISTOGRAM_SPAN_US * 2.0  # among the long ones: the maximum
    assert LatencyHistogram().summary("x") == {} and LatencyHistogram().percentile_us(50) is None


def test_a_lockstep_node_reports_one_latency_per_cycle(tmp_path: Path) -> None:
    contract = load_contract()
    plant_bus, ecu_bus = can.Bus(interface="virtual", channel="lat"), can.Bus(interface="virtual", channel="lat")
    ecu = EcuNode(EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state"),
                  ecu_bus, contract)
    sim = Simulator(make_road("parallel", length_m=80.0), Scenario(speed_kmh=20.0, duration_s=2.0,
                                                                   damper_mode="semi-active"))
    try:
        run_lockstep_pair(PlantNode(sim, plant_bus, contract), ecu, 150)
    finally:
        plant_bus.shutdown()
        ecu_bus.shutdown()
    s = ecu.stats.summary()
    assert s["input_to_command_cycles"] == s["cycles"] >= 149  # the plant's last step may end before its answer
    # a cycle's compute time is part of its frame-to-command latency, so the longest latency is at least it
    assert s["input_to_command_max_us"] >= s["cycle_time_max_us"]
    assert 0 < s["input_to_command_p50_us"] <= s["input_to_command_p99_us"] <= s["input_to_command_max_us"] + 1
