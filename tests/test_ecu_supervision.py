"""The ECU's supervision: receiver checks per message, plausibility, the state machine, spoofed frames."""

from __future__ import annotations

from pathlib import Path

import can
import numpy as np
import pytest

from dbc.codec import Receiver, Transmitter, decode
from dbc.contract import load_contract
from ecu.calibration import EcuCalibration
from ecu.core import EcuCore
from ecu.input_monitor import MessageMonitor, MonitorConfig
from ecu.node import EcuNode
from ecu.plausibility import EstimatePlausibility, SignalPlausibility
from ecu.status_flags import CommandMode, EcuState, Fault
from ecu.supervisor import Supervisor
from ecu.virtual_sensor import VirtualSensor
from tests.onnx_factory import wheel_speed_model

CONTRACT = load_contract()
CAL = EcuCalibration()
INPUTS = {
    "PLANT_IMU_ACCEL": {"accel_x": 0.0, "accel_y": 0.0, "accel_z": 0.2},
    "PLANT_IMU_RATES": {"roll_rate": 0.01, "pitch_rate": -0.02, "yaw_rate": 0.0},
    "PLANT_IMU_ANGLES": {"roll_angle": 0.001, "pitch_angle": 0.002, "yaw_angle": 0.0},
    "PLANT_STEERING": {"steer_wheel_angle": 0.0, "steer_wheel_rate": 0.0},
    "PLANT_WHEEL_SPEEDS_F": {"wheel_speed_fl": 18.0, "wheel_speed_fr": 18.0, "vehicle_speed": 5.5},
    "PLANT_WHEEL_SPEEDS_R": {"wheel_speed_rl": 18.0, "wheel_speed_rr": 18.0},
}


# ------------------------------------------------------------------ receiver checks of one message
def _frames(name: str, n: int) -> list:
    tx = Transmitter(CONTRACT)
    return [tx.frame(name, INPUTS[name]) for _ in range(n)]


def _feed(mon: MessageMonitor, rx: Receiver, fid: int, data: bytes) -> bool:
    last = rx.last_counter(fid)
    return mon.frame(rx.receive(fid, data), last)


def test_message_times_out_after_three_cycles_without_a_frame() -> None:
    mon, rx = MessageMonitor("PLANT_IMU_ACCEL", 16, MonitorConfig()), Receiver(CONTRACT)
    (fid, data), = _frames("PLANT_IMU_ACCEL", 1)
    assert not mon.valid  # never seen
    assert _feed(mon, rx, fid, data)
    mon.tick()
    assert mon.valid
    for cycles_without in (1, 2):
        mon.tick()
        assert mon.valid, cycles_without
    mon.tick()
    assert not mon.valid and mon.timed_out and mon.faults() & Fault.INPUT_TIMEOUT


def test_one_bad_frame_costs_a_frame_but_three_in_a_row_latch_until_the_score_is_back() -> None:
    mon, rx = MessageMonitor("PLANT_IMU_ACCEL", 16, MonitorConfig()), Receiver(CONTRACT)
    frames = _frames("PLANT_IMU_ACCEL", 12)

    def flipped(data: bytes) -> bytes:
        b = bytearray(data)
        b[5] ^= 0x04
        return bytes(b)

    assert _feed(mon, rx, *frames[0])
    assert not _feed(mon, rx, frames[1][0], flipped(frames[1][1]))  # one CRC error: frame rejected ...
    assert mon.valid  # ... the message stays valid
    assert _feed(mon, rx, *frames[2])  # counter advanced by 2 (one frame lost): accepted
    for f in frames[3:6]:
        assert not _feed(mon, rx, f[0], flipped(f[1]))
    assert not mon.valid and mon.faults() & Fault.MESSAGE_INVALID
    assert not _feed(mon, rx, *frames[6])  # intact, but the counter jumped by 4 past the last good frame
    assert _feed(mon, rx, *frames[7]) and not mon.valid  # score 2: still latched
    assert _feed(mon, rx, *frames[8]) and not mon.valid  # score 1
    assert _feed(mon, rx, *frames[9]) and mon.valid  # score 0: valid again


def test_counter_repeated_or_jumping_too_far_is_rejected() -> None:
    mon, rx = MessageMonitor("PLANT_IMU_RATES", 16, MonitorConfig()), Receiver(CONTRACT)
    frames = _frames("PLANT_IMU_RATES", 6)
    assert _feed(mon, rx, *frames[0])
    assert not _feed(mon, rx, *frames[0])  # duplicate
    assert _feed(mon, rx, *frames[1])
    assert not _feed(mon, rx, *frames[5])  # jumped by 4: wrong sequence
    assert mon.rejected == 2 and mon.valid


# ------------------------------------------------------------------ state machine
def test_supervisor_goes_down_at_once_and_up_after_the_recovery_debounce() -> None:
    sup = Supervisor()
    assert sup.update(EcuState.DEGRADED) == EcuState.INIT  # INIT waits for every input
    assert sup.update(EcuState.ACTIVE) == EcuState.ACTIVE
    assert sup.update(EcuState.FAILSAFE) == EcuState.FAILSAFE  # down: at once
    states = [sup.update(EcuState.ACTIVE) for _ in range(10)]
    assert states[:9] == [EcuState.FAILSAFE] * 9 and states[9] == EcuState.ACTIVE
    sup.update(EcuState.DEGRADED)
    mixed = [EcuState.ACTIVE] * 5 + [EcuState.DEGRADED] + [EcuState.ACTIVE] * 9
    assert [sup.update(s) for s in mixed][-1] == EcuState.DEGRADED  # the run was interrupted: not yet
    assert sup.update(EcuState.ACTIVE) == EcuState.ACTIVE
    assert sup.transitions.counts == {"INIT->ACTIVE": 1, "ACTIVE->FAILSAFE": 1, "FAILSAFE->ACTIVE": 1,
                                      "ACTIVE->DEGRADED": 1, "DEGRADED->ACTIVE": 1}


def test_recovery_lands_on_the_worst_state_of_the_better_run() -> None:
    sup = Supervisor()
    sup.update(EcuState.ACTIVE)
    sup.update(EcuState.FAILSAFE)
    for s in [EcuState.ACTIVE, EcuState.DEGRADED] * 5:
        sup.update(s)
    assert sup.state == EcuState.DEGRADED


def test_init_settles_for_what_the_inputs_allow_after_its_timeout() -> None:
    sup = Supervisor()
    states = [sup.update(EcuState.DEGRADED) for _ in range(100)]
    assert states[98] == EcuState.INIT and states[99] == EcuState.DEGRADED


# ------------------------------------------------------------------ plausibility
def test_range_and_rate_of_change_checks() -> None:
    chk = SignalPlausibility(("accel_z", "roll_rate", "pitch_rate"))
    assert chk.check({"accel_z": 1.0, "roll_rate": 0.0, "pitch_rate": 0.0}) == set()
    assert chk.check({"accel_z": 25.0, "roll_rate": 0.0, "pitch_rate": 0.0}) == {"accel_z"}  # > 20 m/s^2
    assert chk.check({"accel_z": 1.0, "roll_rate": 0.0, "pitch_rate": 0.0}) == set()
    assert chk.check({"accel_z": 1.0, "roll_rate": 0.9, "pitch_rate": 0.0}) == {"roll_rate"}  # jumped 0.9 rad/s
    assert chk.check({"accel_z": 1.0, "roll_rate": 0.9, "pitch_rate": 0.0}) == set()  # judged on its own again


def test_a_stuck_accelerometer_is_found_when_pitch_moves_and_not_on_a_flat_road() -> None:
    chk = SignalPlausibility(("accel_z", "roll_rate", "pitch_rate"))
    for _ in range(150):  # flat road: everything constant, nothing is stuck
        assert chk.check({"accel_z": 0.0, "roll_rate": 0.0, "pitch_rate": 0.0}) == set()
    found = [chk.check({"accel_z": 0.3, "roll_rate": 0.0, "pitch_rate": 0.05 * np.sin((k + 1) / 3)})
             for k in range(150)]
    first = next(k for k, bad in enumerate(found) if bad)
    assert found[first] == {"accel_z"} and first == 99  # after the 100-cycle window


def test_estimates_out_of_range_or_jumping_are_rejected() -> None:
    chk = EstimatePlausibility()
    ok = np.ones(4, dtype=bool)
    assert chk.check(np.array([0.1, 0.2, 0.0, -0.1]), ok).all()
    assert chk.check(np.array([0.1, 3.5, np.nan, -2.5]), ok).tolist() == [True, False, False, False]
    assert chk.check(np.array([0.1, 0.0, 0.0, -2.5]), ok).tolist() == [True, True, True, True]


# ------------------------------------------------------------------ the core's laws per state
def _signals(**overrides: float | None) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for values in INPUTS.values():
        out.update(values)
    out.update(overrides)
    return out


def test_core_degrades_to_the_comfort_current_and_fails_safe_without_the_imu(tmp_path: Path) -> None:
    core = EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state")
    assert core.cycle(_signals()).state == EcuState.ACTIVE
    outs = [core.cycle(_signals(wheel_speed_fl=None)) for _ in range(30)]
    assert all(o.state == EcuState.DEGRADED and o.mode == CommandMode.CURRENT for o in outs)
    assert outs[-1].currents_a == pytest.approx(np.full(4, CAL.degraded_current_a))  # rate-limited towards it
    assert outs[0].faults & Fault.VS_INVALID
    out = core.cycle(_signals(pitch_rate=None))
    assert out.state == EcuState.FAILSAFE and out.mode == CommandMode.FAILSAFE
    assert out.currents_a == pytest.approx(np.full(4, CAL.failsafe_current_a))
    back = [core.cycle(_signals()) for _ in range(10)]
    assert [o.state for o in back] == [EcuState.FAILSAFE] * 9 + [EcuState.ACTIVE]


# ------------------------------------------------------------------ the node: timeouts and spoofing
class _Rig:
    """An ECU node on a virtual bus and a tester that sends the plant's input frames."""

    def __init__(self, tmp_path: Path, name: str) -> None:
        self.ecu_bus = can.Bus(interface="virtual", channel=name)
        self.tester = can.Bus(interface="virtual", channel=name)
        core = EcuCore(VirtualSensor.load(wheel_speed_model(tmp_path / "m.onnx")), "skyhook-2state")
        self.node = EcuNode(core, self.ecu_bus, CONTRACT)
        self.tx = Transmitter(CONTRACT)
        self.step = 0

    def cycle(self, skip: tuple[str, ...] = ()):
        for name, values in INPUTS.items():
            if name not in skip:
                fid, data = self.tx.frame(name, values)
                self.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        fid, data = self.tx.frame("RIG_STEP_SYNC", {"step": self.step, "sim_time": self.step / 100})
        self.step += 1
        return self.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def close(self) -> None:
        self.ecu_bus.shutdown()
        self.tester.shutdown()


def test_node_degrades_three_cycles_after_a_message_stops_and_recovers(tmp_path: Path) -> None:
    rig = _Rig(tmp_path, "sup-timeout")
    try:
        assert all(rig.cycle().state == EcuState.ACTIVE for _ in range(5))
        lost = [rig.cycle(skip=("PLANT_WHEEL_SPEEDS_R",)) for _ in range(6)]
        assert [o.state for o in lost[:2]] == [EcuState.ACTIVE] * 2  # the last values hold for 2 cycles
        assert all(o.state == EcuState.DEGRADED and o.faults & Fault.INPUT_TIMEOUT for o in lost[2:])
        back = [rig.cycle() for _ in range(10)]
        assert [o.state for o in back] == [EcuState.DEGRADED] * 9 + [EcuState.ACTIVE]
        status = None
        while (msg := rig.tester.recv(timeout=0)) is not None:
            if msg.arbitration_id == CONTRACT.by_name("ECU_STATUS").frame_id:
                status = decode(msg.arbitration_id, msg.data, last_counter=None)
        assert status is not None and status.values["state"] == EcuState.ACTIVE
        assert rig.node.stats.state_cycles == {"ACTIVE": 5 + 2 + 1, "DEGRADED": 4 + 9}
    finally:
        rig.close()


def test_frames_imitating_the_ecu_are_rejected_and_counted(tmp_path: Path) -> None:
    rig = _Rig(tmp_path, "sup-spoof")
    try:
        rig.cycle()
        cmd_id = CONTRACT.by_name("ECU_DAMPER_CMD").frame_id
        spoof = bytearray(8)
        spoof[1] = 0x05
        rig.node.handle(can.Message(arbitration_id=cmd_id, data=bytes(spoof), is_extended_id=False))
        out = rig.cycle()
        assert rig.node.stats.spoofed_frames == 1 and out.faults & Fault.SPOOFED_FRAME
        assert out.state == EcuState.ACTIVE  # the ECU's own control is unaffected
        assert not rig.cycle().faults & Fault.SPOOFED_FRAME  # per-cycle flags
    finally:
        rig.close()


def test_a_lost_sync_frame_costs_no_cycle(tmp_path: Path) -> None:
    rig = _Rig(tmp_path, "sup-lostsync")
    try:
        for _ in range(3):
            assert rig.cycle() is not None
        for name, values in INPUTS.items():  # a period whose sync is lost
            fid, data = rig.tx.frame(name, values)
            rig.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        rig.tx.frame("RIG_STEP_SYNC", {"step": rig.step, "sim_time": rig.step / 100})  # sent, never received
        rig.step += 1
        fid, data = rig.tx.frame("PLANT_IMU_ACCEL", INPUTS["PLANT_IMU_ACCEL"])
        lost = rig.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
        assert lost is not None and lost.faults & Fault.SYNC_LOST  # the next period's first frame runs it
        out = rig.cycle(skip=("PLANT_IMU_ACCEL",))  # and that period's sync (counter +2) its own
        assert rig.node.stats.cycles == 5 and out is not None and out.state == EcuState.ACTIVE
        assert not out.faults & Fault.SYNC_LOST
    finally:
        rig.close()


def test_without_sync_the_ecu_keeps_cycling_when_an_input_stops(tmp_path: Path) -> None:
    rig = _Rig(tmp_path, "sup-selfpaced")
    try:
        def period(skip: tuple[str, ...] = ()) -> None:
            for name, values in INPUTS.items():
                if name not in skip:
                    fid, data = rig.tx.frame(name, values)
                    rig.node.handle(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

        for _ in range(8):
            period()
        assert rig.node.stats.cycles == 6  # self-paced from the third complete set on
        for _ in range(6):
            period(skip=("PLANT_WHEEL_SPEEDS_R",))
        assert rig.node.stats.cycles == 11  # the repeated frame paces the incomplete periods
        assert rig.node.core.state == EcuState.DEGRADED
    finally:
        rig.close()


def test_an_overrun_is_flagged_in_the_next_status(tmp_path: Path) -> None:
    rig = _Rig(tmp_path, "sup-overrun")
    try:
        rig.node._cycle_budget_s = 0.0  # every cycle takes longer than that
        rig.cycle()
        assert rig.cycle().faults & Fault.OVERRUN and rig.node.stats.overruns == 2
    finally:
        rig.close()
