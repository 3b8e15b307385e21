"""common/idle_gc.py: collection off inside cycles, the due generation run at idle, the old setting restored."""

from __future__ import annotations

import gc
import weakref

import pytest

from common.idle_gc import IdleCollector


class _Node:
    """A reference cycle: only the cyclic collector frees it."""

    def __init__(self) -> None:
        self.me = self


@pytest.fixture(autouse=True)
def _gc_back_on():
    yield
    gc.enable()


def test_automatic_collection_is_off_while_active_and_restored_after() -> None:
    assert gc.isenabled()
    with IdleCollector() as c:
        assert c.active and not gc.isenabled()
        assert gc.get_freeze_count() > 0  # what start-up left is out of the collector's view
    assert gc.isenabled() and not c.active
    assert gc.get_freeze_count() == 0  # and back in it
    gc.disable()
    with IdleCollector():
        pass
    assert not gc.isenabled()  # it was off before: left off


def test_nothing_is_due_below_the_threshold_and_the_youngest_generation_after_it() -> None:
    with IdleCollector() as c:
        gc.collect()
        assert c.due() is None and c.idle() is None
        keep = [[] for _ in range(gc.get_threshold()[0] + 50)]  # tracked containers, alive
        assert c.due() == 0
        assert c.idle() == 0 and c.collections == [1, 0, 0]
        assert gc.get_count()[0] < gc.get_threshold()[0]
        del keep


def test_the_older_generations_are_collected_as_the_automatic_collector_would() -> None:
    t0, t1, _ = gc.get_threshold()
    kept = []
    with IdleCollector() as c:
        gc.collect()
        for _ in range(t1 + 2):
            kept.append([[] for _ in range(t0 + 1)])  # alive: each round's count passes the threshold
            c.idle()
        # a generation is due when its count (collections of the one below since its own) passes its threshold
        assert c.collections == [t1 + 1, 1, 0]


def test_garbage_made_in_cycles_is_freed_at_idle_only() -> None:
    with IdleCollector() as c:
        first = _Node()
        ref = weakref.ref(first)
        del first
        assert ref() is not None  # automatic collection is off
        for _ in range(gc.get_threshold()[0] * 3):
            _Node()
            if ref() is None:
                break
            if gc.get_count()[0] > gc.get_threshold()[0]:
                c.idle()
        assert ref() is None
        assert sum(c.collections) >= 1 and c.summary()["gc_idle_collections"] >= 1


def test_the_nodes_collect_in_their_idle_time_and_leave_the_collector_on(tmp_path) -> None:
    """A lock-step pair over ``virtual`` (two threads): collections ran from the nodes' loops, and the
    automatic collector is back on afterwards."""
    import can

    from dbc.contract import load_contract
    from ecu.core import EcuCore
    from ecu.node import EcuNode
    from ecu.virtual_sensor import VirtualSensor
    from plant.can_node import PlantNode
    from plant.roads.registry import make_road
    from plant.scenario import Scenario
    from plant.simulator import Simulator
    from tests.node_pair import run_lockstep_pair
    from tests.onnx_factory import wheel_speed_model

    contract = load_contract()
    plant_bus, ecu_bus = can.Bus(interface="virtual", channel="idle-gc"), can.Bus(interface="virtual",
                                                                                 channel="idle-gc")
    ecu = EcuNode(EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state"),
                  ecu_bus, contract)
    sim = Simulator(make_road("parallel", length_m=120.0), Scenario(speed_kmh=20.0, duration_s=4.0,
                                                                    damper_mode="semi-active"))
    plant = PlantNode(sim, plant_bus, contract, keep_rows=False)
    try:
        run_lockstep_pair(plant, ecu, 300)
    finally:
        plant_bus.shutdown()
        ecu_bus.shutdown()
    idle = sum(ecu.collector.collections) + sum(plant.collector.collections)
    assert idle >= 1
    assert gc.isenabled()
    assert ecu.summary()["gc_idle_collections"] == sum(ecu.collector.collections)
