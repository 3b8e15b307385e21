"""Node behaviour on a real (virtual) bus: fail-safe on silence, bad frames counted, never a crash."""

from __future__ import annotations

import threading
from pathlib import Path

import can
import numpy as np
import pytest

from dbc.codec import Transmitter, decode
from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.node import EcuNode
from ecu.virtual_sensor import VirtualSensor
from plant.can_node import NodeFailure, PlantNode
from plant.roads.registry import make_road
from plant.scenario import Scenario
from plant.simulator import Simulator
from tests.onnx_factory import wheel_speed_model

CONTRACT = load_contract()


def _sim(duration_s: float = 5.0) -> Simulator:
    return Simulator(make_road("parallel", length_m=80.0),
                     Scenario(speed_kmh=20.0, duration_s=duration_s, damper_mode="semi-active"))


def _pair(name: str):
    return can.Bus(interface="virtual", channel=name), can.Bus(interface="virtual", channel=name)


def _realtime_with_ecu(tmp_path: Path, plant_bus: can.BusABC, ecu_bus: can.BusABC, stop_ecu: threading.Event,
                       after_1_s, shutdown: tuple = ()) -> PlantNode:
    """200 real-time plant steps against a skyhook ECU in a thread; ``after_1_s`` is called 1 s in."""
    ecu = EcuNode(EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state"), ecu_bus,
                  CONTRACT)
    t_ecu = threading.Thread(target=ecu.serve, kwargs={"should_stop": stop_ecu.is_set, "poll_s": 0.01})
    t_ecu.start()
    plant = PlantNode(_sim(), plant_bus, CONTRACT)
    threading.Timer(1.0, after_1_s).start()
    try:
        plant.run_realtime(200)
    finally:
        stop_ecu.set()
        t_ecu.join()
        for bus in (plant_bus, ecu_bus, *shutdown):
            if hasattr(bus, "shutdown"):
                bus.shutdown()
    return plant


def test_realtime_plant_goes_failsafe_three_cycles_after_the_ecu_stops(tmp_path: Path) -> None:
    plant_bus, ecu_bus = _pair("failsafe")
    stop_ecu = threading.Event()
    plant = _realtime_with_ecu(tmp_path, plant_bus, ecu_bus, stop_ecu, after_1_s=stop_ecu.set)
    rec = plant.record()
    cur = rec["damper_current_fl"]
    assert plant.stats.failsafe_events == 1
    assert plant.stats.commands_applied > 50
    assert np.ptp(cur[20:90]) > 0.5  # skyhook was switching while the ECU ran
    assert cur[-1] == pytest.approx(plant.sim.fail_safe_current_a, abs=1e-3)  # valve settled on the fail-safe


def test_lockstep_without_ecu_fails_with_a_clear_message() -> None:
    plant_bus, other = _pair("noecu")
    try:
        plant = PlantNode(_sim(), plant_bus, CONTRACT, answer_timeout_s=0.3)
        with pytest.raises(NodeFailure, match="no valid damper command for step 0"):
            plant.run_lockstep(10)
    finally:
        plant_bus.shutdown()
        other.shutdown()


def test_ecu_counts_bad_frames_and_reports_them_in_status() -> None:
    ecu_bus, tester = _pair("badframes")
    ecu = EcuNode(EcuCore(None, "passive"), ecu_bus, CONTRACT)
    tx = Transmitter(CONTRACT)
    fid, good = tx.frame("PLANT_IMU_ACCEL", {"accel_x": 0.0, "accel_y": 0.0, "accel_z": 0.5})
    corrupted = bytearray(good)
    corrupted[3] ^= 0x10
    bad = [can.Message(arbitration_id=fid, data=bytes(corrupted), is_extended_id=False),  # CRC
           can.Message(arbitration_id=fid, data=good[:5], is_extended_id=False),  # short
           can.Message(arbitration_id=0x7FF, data=b"\x00" * 8, is_extended_id=False),  # unknown id
           can.Message(arbitration_id=fid, data=good, is_extended_id=False),  # valid
           can.Message(arbitration_id=fid, data=good, is_extended_id=False)]  # repeated counter
    try:
        for m in bad:
            assert ecu.handle(m) is None
        assert ecu.stats.invalid_frames == 4
        assert ecu.signals["accel_z"] == pytest.approx(0.5)
        sfid, sync = tx.frame("RIG_STEP_SYNC", {"step": 7, "sim_time": 0.07})
        out = ecu.handle(can.Message(arbitration_id=sfid, data=sync, is_extended_id=False))
        assert out is not None and out.mode == 1  # roll/pitch rates never arrived: fail-safe command
        frames = []
        while (m := tester.recv(timeout=0.2)) is not None:
            frames.append(decode(m.arbitration_id, bytes(m.data), last_counter=None))
        names = {f.name: f for f in frames}
        assert set(names) == {"ECU_DAMPER_CMD", "ECU_VS_ESTIMATES", "ECU_STATUS"}
        status = names["ECU_STATUS"].values
        assert status["rx_invalid"] == 4 and status["state"] == 0
        assert int(status["fault_flags"]) & 0b1111 == 0b1111  # timeout, CRC, counter, length
        assert names["ECU_DAMPER_CMD"].values["step_echo"] == 7
    finally:
        ecu_bus.shutdown()
        tester.shutdown()


class _CorruptingBus:
    """The ECU's bus, but from a moment on every damper command goes out with one bit flipped."""

    def __init__(self, bus: can.BusABC, command_id: int) -> None:
        self.bus, self.command_id, self.corrupt = bus, command_id, threading.Event()

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if self.corrupt.is_set() and msg.arbitration_id == self.command_id:
            data = bytearray(msg.data)
            data[4] ^= 0x01
            msg = can.Message(arbitration_id=msg.arbitration_id, data=bytes(data), is_extended_id=False)
        self.bus.send(msg, timeout)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        return self.bus.recv(timeout)


def test_realtime_plant_goes_failsafe_on_invalid_commands_and_records_it(tmp_path: Path) -> None:
    plant_bus, ecu_bus = _pair("invalidcmd")
    corrupting = _CorruptingBus(ecu_bus, CONTRACT.by_name("ECU_DAMPER_CMD").frame_id)
    plant = _realtime_with_ecu(tmp_path, plant_bus, corrupting, threading.Event(),  # type: ignore[arg-type]
                               after_1_s=corrupting.corrupt.set, shutdown=(ecu_bus,))
    rec = plant.record()
    assert plant.stats.failsafe_events == 1 and plant.stats.invalid_commands > 50
    flag, events = rec["damper_failsafe"], rec["failsafe_events"]
    assert flag[0] == 1 and flag[60] == 0 and flag[-1] == 1  # fail-safe until the first command, then again
    entered = int(np.argmax((flag == 1) & (np.arange(len(flag)) > 60)))
    first_bad = entered - 3  # three cycles of invalid commands, then the switch
    # the corruption starts 1 s after the timer, about step 100; a loaded machine starts the loop later or skips
    assert np.all(flag[60:entered] == 0) and np.all(events[entered:] == 1) and 60 < first_bad <= 150


def test_plant_ignores_extended_and_remote_look_alikes_and_counts_commands_outside_the_range() -> None:
    plant_bus, other = _pair("lookalikes")
    try:
        plant = PlantNode(_sim(), plant_bus, CONTRACT)
        tx = Transmitter(CONTRACT)
        cmd = {"mode": 0, "current_fl": 1.8, "current_fr": 0.8, "current_rl": 0.8, "current_rr": 0.8, "step_echo": 0}
        fid, data = tx.frame("ECU_DAMPER_CMD", cmd)
        assert plant._command(can.Message(arbitration_id=fid, data=data, is_extended_id=True)) is None
        assert plant._command(can.Message(arbitration_id=fid, is_remote_frame=True, is_extended_id=False)) is None
        got = plant._command(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        assert got is not None
        plant._apply(got[0], got[1])
        assert plant.stats.commands_outside_limits == 1
    finally:
        plant_bus.shutdown()
        other.shutdown()


def test_the_plant_counts_a_failsafe_request_as_an_event_and_passive_equivalent_as_the_ecus_choice() -> None:
    """Mode 2 (passive_equivalent: the guard, a law's speed domain) applies the damper's own setting, as mode 1
    (failsafe) does, but only mode 1 is a fail-safe event and sets the record's damper_failsafe."""
    bus = can.Bus(interface="virtual", channel="modes")
    try:
        plant = PlantNode(_sim(), bus, CONTRACT)
        soft = np.full(4, 0.5)
        for mode, events, in_failsafe in ((0, 0, False), (2, 0, False), (0, 0, False), (2, 0, False),
                                          (1, 1, True), (2, 1, False), (1, 2, True), (1, 2, True)):
            plant._apply(soft, mode)
            assert (plant.stats.failsafe_events, plant.in_failsafe) == (events, in_failsafe), mode
            expected = soft if mode == 0 else plant.failsafe_current
            assert np.array_equal(plant.applied, expected)
    finally:
        bus.shutdown()
