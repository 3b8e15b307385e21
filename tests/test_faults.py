"""Fault injection, the pure part: spec parsing, one-line errors, and every transform of FaultStage."""

from __future__ import annotations

import random

import numpy as np
import pytest

from dbc.codec import Receiver, Transmitter, Validity, decode
from dbc.contract import default_contract
from dbc.errors import DbcError
from ecu.status_flags import EcuState, Fault
from rig.cli.inject import split_faults
from rig.injection.analysis import fault_signs
from rig.injection.flood import PLAUSIBLE_CURRENT_A, SPOOF_MESSAGE, spoof_payload, unknown_frame
from rig.injection.spec import KINDS, FaultSpec, FaultSpecError, parse_fault
from rig.injection.stage import FaultStage, Output

C = default_contract()
ACCEL = C.by_name("PLANT_IMU_ACCEL")
RATES = C.by_name("PLANT_IMU_RATES")


def accel_frames(n: int, seed: int = 1) -> list[tuple[int, bytes]]:
    """``n`` valid PLANT_IMU_ACCEL frames, counters 0, 1, 2 ... as the plant sends them."""
    rng = random.Random(seed)
    tx = Transmitter()
    return [tx.frame(ACCEL.name, {"accel_x": rng.uniform(-5, 5), "accel_y": rng.uniform(-5, 5),
                                  "accel_z": rng.uniform(-5, 5)}) for _ in range(n)]


def run(stage: FaultStage, frames: list[tuple[int, bytes]], t0: float = 100.0) -> list[Output]:
    out: list[Output] = []
    for i, (fid, data) in enumerate(frames):
        out += stage.process(fid, data, t0 + i * 0.01)
    return out


# ----------------------------------------------------------------------------- parsing

@pytest.mark.parametrize(("text", "expected"), [
    ("drop:PLANT_IMU_ACCEL,p=0.5,start=3,stop=6",
     FaultSpec("drop", "PLANT_IMU_ACCEL", probability=0.5, start_s=3.0, stop_s=6.0)),
    ("delay:PLANT_WHEEL_SPEEDS_F,delay=0.05", FaultSpec("delay", "PLANT_WHEEL_SPEEDS_F", delay_s=0.05)),
    ("stuck-signal:PLANT_IMU_ACCEL.accel_z,start=3",
     FaultSpec("stuck-signal", "PLANT_IMU_ACCEL", "accel_z", start_s=3.0)),
    ("stuck-signal:PLANT_IMU_ACCEL.accel_z,value=1.5", FaultSpec("stuck-signal", "PLANT_IMU_ACCEL", "accel_z",
                                                                 value=1.5)),
    ("flood-unknown,rate=2000", FaultSpec("flood-unknown", rate_hz=2000.0)),
    ("spoof-command,rate=100,mode=data-id", FaultSpec("spoof-command", rate_hz=100.0, mode="data-id")),
    ("reorder", FaultSpec("reorder")),
    (" bitflip : ECU_DAMPER_CMD , seed=0x10 ", FaultSpec("bitflip", "ECU_DAMPER_CMD", seed=16)),
    ("delay,delay=0.0123456789,p=0.25", FaultSpec("delay", delay_s=0.0123456789, probability=0.25)),
])
def test_parse_examples_and_read_back(text: str, expected: FaultSpec) -> None:
    spec = parse_fault(text)
    assert spec == expected
    assert parse_fault(spec.to_text()) == spec


@pytest.mark.parametrize(("text", "names"), [
    ("dorp:PLANT_IMU_ACCEL", ["unknown kind 'dorp'", *KINDS]),
    ("drop:NO_SUCH_MSG", ["no message 'NO_SUCH_MSG'", "PLANT_IMU_ACCEL", "ECU_DAMPER_CMD"]),
    ("drop:PLANT_IMU_ACCEL,delay=1", ["option 'delay' does not apply to drop", "p, start, stop, seed"]),
    ("drop:PLANT_IMU_ACCEL,p=1.5", ["p=1.5 outside 0..1"]),
    ("drop:PLANT_IMU_ACCEL,p=half", ["p=half is not a number"]),
    ("drop:PLANT_IMU_ACCEL,p", ["'p' is not KEY=VALUE"]),
    ("drop,start=5,stop=2", ["start=5 stop=2"]),
    ("delay:PLANT_IMU_ACCEL", ["delay needs delay=SECONDS > 0"]),
    ("stuck-signal:PLANT_IMU_ACCEL", ["needs MESSAGE.SIGNAL"]),
    ("stuck-signal:PLANT_IMU_ACCEL.accel_q", ["no signal 'accel_q'", "accel_x, accel_y, accel_z"]),
    ("stuck-signal:PLANT_IMU_ACCEL.accel_z,value=99", ["value=99 outside"]),
    ("drop:PLANT_IMU_ACCEL.accel_z", ["drop takes a message, not a signal"]),
    ("flood-unknown:PLANT_IMU_ACCEL", ["takes no message"]),
    ("spoof-command,mode=both", ["mode=both", "crc, data-id"]),
    ("flood-unknown,rate=0", ["rate=0"]),
    ("drop,seed=x", ["seed=x is not an integer"]),
])
def test_bad_specs_are_one_line_naming_the_bad_part(text: str, names: list[str]) -> None:
    with pytest.raises(FaultSpecError) as info:
        parse_fault(text)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"fault '{text}': ")
    for name in names:
        assert name in msg
    assert isinstance(info.value, DbcError) and isinstance(info.value, ValueError)


def test_directions_follow_the_dbc_sender() -> None:
    faults = [parse_fault(t) for t in ("drop:PLANT_IMU_ACCEL", "drop:ECU_DAMPER_CMD", "bitflip", "flood-unknown")]
    to_ecu, to_plant, flood = split_faults(faults)
    assert [f.message for f in to_ecu] == ["PLANT_IMU_ACCEL", None]
    assert [f.message for f in to_plant] == ["ECU_DAMPER_CMD", None]
    assert [f.kind for f in flood] == ["flood-unknown"]


def test_stage_refuses_flood_kinds() -> None:
    with pytest.raises(FaultSpecError, match="flood node"):
        FaultStage([parse_fault("spoof-command")])


# ----------------------------------------------------------------------------- transforms

def test_drop_half_of_10000_frames() -> None:
    stage = FaultStage([parse_fault("drop:PLANT_IMU_ACCEL,p=0.5,seed=7")])
    frames = accel_frames(10_000)
    out = run(stage, frames)
    assert 0.48 <= 1 - len(out) / len(frames) <= 0.52
    assert stage.counters["dropped"] == len(frames) - len(out)
    sent = {d for _, d in frames}
    assert all(o.data in sent for o in out)  # what passes is untouched


def test_drop_is_reproducible_per_seed() -> None:
    frames = accel_frames(500)
    a = run(FaultStage([parse_fault("drop,p=0.3,seed=1")]), frames)
    b = run(FaultStage([parse_fault("drop,p=0.3,seed=1")]), frames)
    c = run(FaultStage([parse_fault("drop,p=0.3,seed=2")]), frames)
    assert a == b and a != c


def test_a_fault_leaves_other_messages_alone() -> None:
    stage = FaultStage([parse_fault("drop:PLANT_IMU_RATES")])
    frames = accel_frames(50)
    assert [(o.frame_id, o.data) for o in run(stage, frames)] == frames


def test_delay_sets_the_due_time() -> None:
    stage = FaultStage([parse_fault("delay:PLANT_IMU_ACCEL,delay=0.05")])
    (fid, data), = accel_frames(1)
    assert stage.process(fid, data, 10.0) == [Output(10.05, fid, data)]
    assert stage.counters["delayed"] == 1


def test_duplicate_emits_twice() -> None:
    stage = FaultStage([parse_fault("duplicate:PLANT_IMU_ACCEL")])
    (fid, data), = accel_frames(1)
    assert stage.process(fid, data, 1.0) == [Output(1.0, fid, data)] * 2


def test_reorder_swaps_pairs_and_flush_releases_the_held_frame() -> None:
    stage = FaultStage([parse_fault("reorder:PLANT_IMU_ACCEL")])
    frames = accel_frames(5)
    out = run(stage, frames)
    assert [o.data for o in out] == [frames[i][1] for i in (1, 0, 3, 2)]
    assert [o.data for o in stage.flush()] == [frames[4][1]]
    assert stage.counters["reordered"] == 3  # frames held back, the last one released by flush()
    rx = Receiver()
    validity = [rx.receive(o.frame_id, o.data).validity for o in out]
    assert all(v == Validity.COUNTER_SKIPPED for v in validity[1:])  # counters 1, 0, 3, 2


def test_bitflip_flips_one_bit_and_fails_the_crc() -> None:
    stage = FaultStage([parse_fault("bitflip:PLANT_IMU_ACCEL")])
    frames = accel_frames(1000)
    out = run(stage, frames)
    assert len(out) == len(frames) and stage.counters["corrupted"] == len(frames)
    bits = set()
    for (fid, data), o in zip(frames, out, strict=True):
        diff = int.from_bytes(data, "little") ^ int.from_bytes(o.data, "little")
        assert diff.bit_count() == 1
        bits.add(diff.bit_length() - 1)
        assert decode(fid, o.data, last_counter=None).validity == Validity.BAD_CRC
    assert len(bits) == 64  # every bit of the payload, CRC and counter included, can be hit


def test_freeze_counter_keeps_a_valid_crc_and_repeats_the_counter() -> None:
    stage = FaultStage([parse_fault("freeze-counter:PLANT_IMU_ACCEL")])
    frames = accel_frames(40)[5:]  # the first frame in the window has counter 5
    out = run(stage, frames)
    rx = Receiver()
    decoded = [rx.receive(o.frame_id, o.data) for o in out]
    assert all(Validity.BAD_CRC not in d.validity for d in decoded)
    assert {d.counter for d in decoded} == {5}
    assert all(d.validity == Validity.COUNTER_REPEATED for d in decoded[1:])
    originals = [decode(f, d, last_counter=None).values for f, d in frames]
    assert [d.values for d in decoded] == originals  # only the counter (and so the CRC) changed


def test_stuck_signal_at_fault_start_value_passes_every_check() -> None:
    stage = FaultStage([parse_fault("stuck-signal:PLANT_IMU_ACCEL.accel_z")])
    frames = accel_frames(30)
    out = run(stage, frames)
    first = decode(*frames[0], last_counter=None).values["accel_z"]
    rx = Receiver()
    for (fid, data), o in zip(frames, out, strict=True):
        d, orig = rx.receive(o.frame_id, o.data), decode(fid, data, last_counter=None)
        assert d.ok, d.validity  # CRC and counter sequence intact: only plausibility can notice
        assert d.values["accel_z"] == first and d.counter == orig.counter
        assert (d.values["accel_x"], d.values["accel_y"]) == (orig.values["accel_x"], orig.values["accel_y"])
    assert stage.counters["stuck"] == len(frames)


def test_stuck_signal_with_a_given_value() -> None:
    stage = FaultStage([parse_fault("stuck-signal:PLANT_IMU_ACCEL.accel_z,value=1.5")])
    out = run(stage, accel_frames(10))
    assert {decode(o.frame_id, o.data, last_counter=None).values["accel_z"] for o in out} == {1.5}


def test_outside_the_window_nothing_changes() -> None:
    specs = [parse_fault(f"{k}:PLANT_IMU_ACCEL{extra},start=3,stop=6") for k, extra in (
        ("drop", ""), ("delay", ",delay=0.1"), ("duplicate", ""), ("reorder", ""), ("bitflip", ""),
        ("freeze-counter", ""), ("stuck-signal", ".accel_x"))]
    stage = FaultStage(specs, wall_t=1000.0)
    frames = accel_frames(20)
    assert [(o.frame_id, o.data) for o in run(stage, frames)] == frames  # sim time 0: before the window
    stage.set_time(3.0, 1003.0)
    assert run(stage, frames) != [Output(100.0 + i * 0.01, f, d) for i, (f, d) in enumerate(frames)]
    stage.set_time(6.0, 1006.0)
    stage.flush()
    assert [(o.frame_id, o.data) for o in run(stage, frames)] == frames
    window = stage.report()[0]["windows"]
    assert window == [{"on_wall_time": 1003.0, "on_sim_time": 3.0, "off_wall_time": 1006.0, "off_sim_time": 6.0}]
    assert stage.report()[0]["counters"] == {"seen": 60, "in_window": 20, "dropped": 20}


def test_freeze_restarts_when_the_window_reopens() -> None:
    stage = FaultStage([parse_fault("freeze-counter:PLANT_IMU_ACCEL,start=1,stop=2")])
    frames = accel_frames(12)
    stage.set_time(1.0, 0.0)
    first = run(stage, frames[2:5])
    stage.set_time(0.0, 0.0)  # a restarted run: time goes back, the fault switches off
    stage.set_time(1.5, 0.0)
    second = run(stage, frames[8:11])
    assert {decode(o.frame_id, o.data, last_counter=None).counter for o in first} == {2}
    assert {decode(o.frame_id, o.data, last_counter=None).counter for o in second} == {8}
    assert len(stage.report()[0]["windows"]) == 2


def test_faults_chain_in_order() -> None:
    stage = FaultStage([parse_fault("duplicate:PLANT_IMU_ACCEL"), parse_fault("delay:PLANT_IMU_ACCEL,delay=0.2")])
    (fid, data), = accel_frames(1)
    assert stage.process(fid, data, 0.0) == [Output(0.2, fid, data)] * 2
    assert stage.counters == {"frames_in": 1, "frames_out": 2, "duplicated": 1, "delayed": 2}


def test_freeze_and_stuck_leave_foreign_and_corrupt_frames_alone() -> None:
    stage = FaultStage([parse_fault("freeze-counter"), parse_fault("stuck-signal:PLANT_IMU_ACCEL.accel_z,value=1")])
    (fid, data), = accel_frames(1)
    corrupt = bytes([data[0] ^ 0xFF]) + data[1:]
    assert stage.process(0x7FF, b"\x01\x02", 0.0) == [Output(0.0, 0x7FF, b"\x01\x02")]
    assert stage.process(fid, corrupt, 0.0) == [Output(0.0, fid, corrupt)]


# ----------------------------------------------------------------------------- flood frames

def test_unknown_frames_have_ids_outside_the_contract() -> None:
    rng = random.Random(3)
    for _ in range(500):
        fid, data = unknown_frame(rng, C)
        assert 0 <= fid < 0x800 and len(data) == 8
        assert decode(fid, data, last_counter=None).validity == Validity.UNKNOWN_ID


@pytest.mark.parametrize("mode", ["crc", "data-id"])
def test_spoofed_commands_look_plausible_and_fail_the_crc(mode: str) -> None:
    spec = C.by_name(SPOOF_MESSAGE)
    rng = random.Random(5)
    for counter in list(range(16)) * 20:
        data = spoof_payload(spec, rng, counter, mode)
        d = decode(spec.frame_id, data, last_counter=None)
        assert d.validity == Validity.BAD_CRC and d.counter == counter
        currents = [v for k, v in d.values.items() if k.startswith("current_")]
        assert all(PLAUSIBLE_CURRENT_A[0] - 0.002 <= c <= PLAUSIBLE_CURRENT_A[1] + 0.002 for c in currents)
        assert d.values["mode"] == 0


def test_an_overrun_alone_is_no_sign_of_a_fault_but_any_other_flag_or_state_is() -> None:
    """A loaded machine flags OVERRUN in fault-free runs too: it must not make a row 'detected' or delay recovery."""
    states = np.array([EcuState.ACTIVE, EcuState.ACTIVE, EcuState.ACTIVE, EcuState.DEGRADED, EcuState.ACTIVE])
    flags = np.array([0, int(Fault.OVERRUN), int(Fault.OVERRUN | Fault.CRC), 0, int(Fault.INPUT_TIMEOUT)])
    assert fault_signs(states, flags).tolist() == [False, False, True, True, True]
