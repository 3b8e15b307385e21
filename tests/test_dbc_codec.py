"""Encode/decode with E2E Profile 2 for every message of the contract."""

from __future__ import annotations

import math
import random

import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dbc.codec import Decoded, Receiver, Transmitter, Validity, clamp, decode, encode, quantize, usable
from dbc.contract import DBC_PATH, Contract, MessageSpec, default_contract, load_contract
from dbc.errors import CodecError, SignalRangeError, UnknownMessageError

C = default_contract()
MESSAGES = C.messages
by_name = pytest.mark.parametrize("spec", MESSAGES, ids=lambda m: m.name)


def _values(spec: MessageSpec, kind: str, rng: random.Random | None = None) -> dict[str, float]:
    out = {}
    for s in spec.signals:
        if kind == "min":
            out[s.name] = s.minimum
        elif kind == "max":
            out[s.name] = s.maximum
        elif kind == "zero":
            out[s.name] = 0.0
        else:
            assert rng is not None
            out[s.name] = rng.uniform(s.minimum, s.maximum)
    return out


def _raw_payload(spec: MessageSpec, raw: dict[str, int], counter: int) -> bytes:
    """A frame with arbitrary raw values (bypassing range checks) and a correct CRC."""
    full = {s.name: 0 for s in spec.signals} | raw | {"crc": 0, "counter": counter}
    data = bytearray(spec.db_message.encode(full, scaling=False, strict=False))
    data[0] = compute_profile2_crc(bytes(data), spec.data_id(counter))
    return bytes(data)


@by_name
@pytest.mark.parametrize("kind", ["min", "max", "zero", "random"])
def test_round_trip_within_half_a_step(spec: MessageSpec, kind: str) -> None:
    rng = random.Random(hash((spec.name, kind)) & 0xFFFF)
    for counter in (0, 7, 15):
        values = _values(spec, kind, rng)
        data = encode(spec, values, counter)
        assert len(data) == 8
        d = decode(spec.frame_id, data, last_counter=None)
        assert d.ok and d.name == spec.name and d.counter == counter
        assert set(d.values) == set(spec.signal_names)
        for s in spec.signals:
            assert abs(d.values[s.name] - values[s.name]) <= s.scale / 2 * (1 + 1e-9), s.name
            assert isinstance(d.values[s.name], float)
            if kind in ("min", "max", "zero"):  # on the grid: exact, and inside the DBC range
                assert d.values[s.name] == values[s.name], s.name
        assert quantize(spec, values) == d.values


@by_name
def test_crc_is_cantools_profile2(spec: MessageSpec) -> None:
    values = _values(spec, "random", random.Random(spec.frame_id))
    for counter in range(16):
        data = encode(spec.name, values, counter)
        assert data[1] & 0x0F == counter
        assert data[0] == compute_profile2_crc(data, (spec.data_id_base + counter) & 0xFF)


@by_name
def test_any_flipped_bit_is_a_bad_crc(spec: MessageSpec) -> None:
    values = _values(spec, "random", random.Random(spec.frame_id + 1))
    for counter in (0, 9, 15):
        data = encode(spec, values, counter)
        for bit in range(64):
            corrupt = bytearray(data)
            corrupt[bit // 8] ^= 1 << (bit % 8)
            d = decode(spec.frame_id, bytes(corrupt), last_counter=(counter - 1) % 16)
            assert d.validity == Validity.BAD_CRC, (counter, bit)
            assert not d.ok


@by_name
def test_counter_checks(spec: MessageSpec) -> None:
    values = _values(spec, "zero")
    assert decode(spec.frame_id, encode(spec, values, 4), last_counter=3).ok
    assert decode(spec.frame_id, encode(spec, values, 0), last_counter=15).ok
    assert decode(spec.frame_id, encode(spec, values, 4), last_counter=4).validity == Validity.COUNTER_REPEATED
    assert decode(spec.frame_id, encode(spec, values, 6), last_counter=4).validity == Validity.COUNTER_SKIPPED
    assert decode(spec.frame_id, encode(spec, values, 3), last_counter=4).validity == Validity.COUNTER_SKIPPED
    assert decode(spec.frame_id, encode(spec, values, 11), last_counter=None).ok


@by_name
def test_wrong_length_is_reported_not_raised(spec: MessageSpec) -> None:
    data = encode(spec, _values(spec, "max"), 1)
    for bad in (data[:7], b"", data + b"\x00"):
        d = decode(spec.frame_id, bad, last_counter=0)
        assert d.validity == Validity.BAD_LENGTH and d.name == spec.name and d.values == {} and d.counter is None


def test_unknown_and_extended_ids() -> None:
    data = encode("ECU_DAMPER_CMD", _values(C.by_name("ECU_DAMPER_CMD"), "zero"), 0)
    unknown = decode(0x7FF, data, last_counter=None)
    assert unknown == Decoded(0x7FF, None, {}, None, Validity.UNKNOWN_ID) and not unknown.ok
    assert decode(0x100, data, last_counter=None, extended=True).validity == Validity.UNKNOWN_ID


def test_out_of_range_values_are_flagged() -> None:
    angles, status = C.by_name("PLANT_IMU_ANGLES"), C.by_name("ECU_STATUS")
    d = decode(angles.frame_id, _raw_payload(angles, {"yaw_angle": 32000}, 2), last_counter=1)
    assert d.validity == Validity.OUT_OF_RANGE and d.values["yaw_angle"] == pytest.approx(3.2)
    d = decode(status.frame_id, _raw_payload(status, {"state": 5}, 2), last_counter=0)
    assert d.validity == Validity.OUT_OF_RANGE | Validity.COUNTER_SKIPPED
    assert d.validity.reasons == ("COUNTER_SKIPPED", "OUT_OF_RANGE")


@by_name
def test_strict_encode_rejects_out_of_range(spec: MessageSpec) -> None:
    for s in spec.signals:
        for bad in (s.maximum + s.scale, s.minimum - s.scale, math.nan, math.inf):
            values = _values(spec, "zero") | {s.name: bad}
            with pytest.raises(CodecError) as info:
                encode(spec, values, 0)
            assert isinstance(info.value, SignalRangeError)
            text = str(info.value)
            assert spec.name in text and s.name in text and repr(bad) in text and str(s.maximum) in text


def test_encode_rejects_bad_calls() -> None:
    spec = C.by_name("PLANT_STEERING")
    good = _values(spec, "zero")
    with pytest.raises(CodecError, match="missing"):
        encode(spec, {"steer_wheel_angle": 0.0}, 0)
    with pytest.raises(CodecError, match="unknown"):
        encode(spec, good | {"steer_wheel_anlge": 0.0}, 0)
    with pytest.raises(CodecError, match="counter"):
        encode(spec, good, 16)
    with pytest.raises(UnknownMessageError):
        encode("NO_SUCH_MESSAGE", good, 0)


def test_non_strict_encode_saturates() -> None:
    spec = C.by_name("ECU_DAMPER_CMD")
    values = _values(spec, "zero") | {"current_fl": 5.0, "current_fr": -1.0}
    d = decode(spec.frame_id, encode(spec, values, 0, strict=False), last_counter=None)
    assert d.ok and d.values["current_fl"] == 2.046 and d.values["current_fr"] == 0.0


def test_clamp_saturates_to_the_dbc_range() -> None:
    spec = C.by_name("ECU_DAMPER_CMD")
    clamped, n = clamp(spec, {"current_fl": 3.0, "current_fr": -0.1, "current_rl": 1.2, "current_rr": math.nan})
    assert clamped == {"current_fl": 2.046, "current_fr": 0.0, "current_rl": 1.2, "current_rr": 0.0}
    assert n == 3
    angles = C.by_name("PLANT_IMU_ANGLES")
    assert clamp(angles, {"yaw_angle": -4.0}) == ({"yaw_angle": -3.1416}, 1)
    assert clamp(angles, {"yaw_angle": 1.0}) == ({"yaw_angle": 1.0}, 0)
    encode(spec, _values(spec, "zero") | clamp(spec, {"current_fl": 9.9})[0], 0)  # strict encode accepts it


def test_quantize_applies_can_resolution_and_saturation() -> None:
    spec = C.by_name("PLANT_IMU_ACCEL")
    q = quantize(spec, {"accel_z": 9.81234, "accel_x": 40.0})
    assert q == {"accel_z": 9.812, "accel_x": 32.767}
    assert quantize("ECU_DAMPER_CMD", {"current_fl": 0.3011}) == {"current_fl": 0.302}


def test_transmitter_counters_wrap_and_receiver_accepts_the_wrap() -> None:
    tx, rx = Transmitter(), Receiver()
    spec = C.by_name("PLANT_IMU_RATES")
    values = _values(spec, "zero")
    counters = []
    for _ in range(40):
        frame_id, data = tx.frame(spec.name, values)
        assert frame_id == spec.frame_id
        d = rx.receive(frame_id, data)
        assert d.ok, d
        counters.append(d.counter)
    assert counters[:18] == [*range(16), 0, 1]
    assert rx.invalid_frames == 0 and rx.frames == 40 and rx.last_counter(spec.frame_id) == 39 % 16
    # counters are per message
    assert tx.next_counter(spec.name) == 40 % 16 and tx.next_counter("PLANT_IMU_ACCEL") == 0
    # a failed encode does not consume a counter
    with pytest.raises(CodecError):
        tx.frame(spec.name, values | {"roll_rate": 99.0})
    assert tx.next_counter(spec.name) == 40 % 16


def test_receiver_state_and_statistics() -> None:
    tx, rx = Transmitter(), Receiver()
    spec = C.by_name("PLANT_STEERING")
    values = _values(spec, "zero")
    frames = [tx.frame(spec.name, values)[1] for _ in range(5)]  # counters 0..4
    assert rx.receive(spec.frame_id, frames[0]).ok
    assert rx.receive(spec.frame_id, frames[0]).validity == Validity.COUNTER_REPEATED
    corrupt = bytes([frames[1][0] ^ 0xFF]) + frames[1][1:]
    assert rx.receive(spec.frame_id, corrupt).validity == Validity.BAD_CRC
    assert rx.receive(spec.frame_id, frames[1]).ok  # a bad CRC does not move the counter
    assert rx.receive(spec.frame_id, frames[3]).validity == Validity.COUNTER_SKIPPED
    assert rx.receive(spec.frame_id, frames[4]).ok  # re-synchronised on the skip
    assert rx.receive(spec.frame_id, frames[4][:3]).validity == Validity.BAD_LENGTH
    assert rx.receive(0x123, frames[4]).validity == Validity.UNKNOWN_ID
    assert rx.invalid_counts == {"COUNTER_REPEATED": 1, "BAD_CRC": 1, "COUNTER_SKIPPED": 1, "BAD_LENGTH": 1,
                                 "UNKNOWN_ID": 1}
    assert rx.invalid_frames == 5 and rx.frames == 8
    rx.reset(spec.frame_id)
    assert rx.last_counter(spec.frame_id) is None
    assert rx.receive(spec.frame_id, frames[2]).ok  # first frame after a reset: no counter check


FRAME_IDS = st.one_of(st.sampled_from(C.frame_ids), st.integers(0, 0x7FF), st.integers(0, 0x1FFFFFFF))


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frames=st.lists(st.tuples(FRAME_IDS, st.binary(min_size=0, max_size=8)), min_size=1, max_size=5))
def test_receiver_never_raises_on_random_bytes(frames: list[tuple[int, bytes]]) -> None:
    rx = Receiver()
    for frame_id, data in frames:
        d = rx.receive(frame_id, data)
        assert isinstance(d.validity, Validity)
        assert d.ok == (d.validity == Validity.OK)
        if frame_id not in C.frame_ids:
            assert d.validity == Validity.UNKNOWN_ID
        elif len(data) != 8:
            assert d.validity == Validity.BAD_LENGTH
        if d.ok:
            spec = C.by_frame_id(frame_id)
            assert all(s.minimum <= d.values[s.name] <= s.maximum for s in spec.signals)
    assert rx.frames == len(frames)


def _used_bits(spec: MessageSpec) -> bytes:
    ones = {s.name: -1 if s.is_signed else (1 << s.length) - 1 for s in spec.db_message.signals}
    return spec.db_message.encode(ones, scaling=False, strict=False)


USED_BITS = {m.frame_id: _used_bits(m) for m in MESSAGES}


@settings(max_examples=2000, deadline=None)
@given(body=st.binary(min_size=7, max_size=7), index=st.integers(0, len(MESSAGES) - 1),
       last=st.one_of(st.none(), st.integers(0, 15)), fix_crc=st.booleans())
def test_decode_of_random_full_frames_is_consistent(body: bytes, index: int, last: int | None, fix_crc: bool) -> None:
    spec = MESSAGES[index]
    counter = body[0] & 0x0F
    good_crc = compute_profile2_crc(b"\x00" + body, spec.data_id(counter))
    data = bytes([good_crc if fix_crc else good_crc ^ 0x5A]) + body
    d = decode(spec.frame_id, data, last_counter=last)
    assert d.name == spec.name and d.counter == counter
    assert (Validity.BAD_CRC in d.validity) == (not fix_crc)
    if last is not None and fix_crc:
        assert (Validity.COUNTER_REPEATED in d.validity) == (counter == last)
        assert (Validity.COUNTER_SKIPPED in d.validity) == (counter not in (last, (last + 1) % 16))
    if fix_crc and Validity.OUT_OF_RANGE not in d.validity:
        # an in-range frame re-encodes to the same bytes, except for the unused bits (and hence the CRC)
        again = encode(spec, d.values, counter)
        assert again[1:] == bytes(a & m for a, m in zip(data[1:], USED_BITS[spec.frame_id][1:], strict=True))


def test_usable_accepts_one_lost_frame_but_not_a_repeat_or_a_bigger_jump() -> None:
    tx = Transmitter()
    frames = [tx.frame("ECU_DAMPER_CMD", {"mode": 0, "current_fl": 0.8, "current_fr": 0.8, "current_rl": 0.8,
                                          "current_rr": 0.8, "step_echo": 0}) for _ in range(6)]
    rx = Receiver()
    seq = [(0, True), (2, True), (2, False), (5, False), (0, False)]  # ok, one lost, repeat, jump 3, jump 11
    for index, expected in seq:
        fid, data = frames[index]
        last = rx.last_counter(fid)
        assert usable(rx.receive(fid, data), last) is expected, index


FD = load_contract(DBC_PATH.with_name("suspension_fd.dbc"))


# Layouts neither contract has: offsets of both signs, scales without a whole inverse (the codec's ``scale``
# branch), limits off the raw grid, 33- and 32-bit signals, a 64-byte frame ending in a signal, data ID bases
# whose counters wrap past 255. Added to the FD contract's text.
_SYNTHETIC_MESSAGES = """
BO_ 1024 SYNTH_64: 64 PLANT
 SG_ crc : 0|8@1+ (1,0) [0|255] "" ECU
 SG_ counter : 8|4@1+ (1,0) [0|15] "" ECU
 SG_ temp : 12|12@1+ (0.1,-40) [-40|250] "degC" ECU
 SG_ third : 24|10@1- (0.3,0) [-150|150] "" ECU
 SG_ off_signed : 34|14@1- (0.07,12.5) [-300|500] "" ECU
 SG_ kelvin : 48|16@1+ (0.01,273.15) [273.15|600] "K" ECU
 SG_ neg_off : 64|8@1+ (0.5,-10) [-10|100] "" ECU
 SG_ odd : 72|7@1- (3,1) [-150|150] "" ECU
 SG_ big : 79|33@1+ (1,0) [0|8589934591] "" ECU
 SG_ frac : 112|20@1- (1.2345e-05,-0.001) [-6|6] "" ECU
 SG_ offgrid : 132|9@1+ (0.25,0) [0.1|99.9] "" ECU
 SG_ narrow : 141|11@1- (0.002,0) [-1.001|1.003] "" ECU
 SG_ wide_off : 152|24@1- (0.001,-1000.5) [-9000|7000] "" ECU
 SG_ bit1 : 176|1@1+ (1,0) [0|1] "" ECU
 SG_ third_steps : 177|12@1+ (0.3333333333333333,0) [0|1000] "" ECU
 SG_ tail : 480|32@1- (0.1,5) [-200000000|200000000] "" ECU

BO_ 1040 SYNTH_8: 8 PLANT
 SG_ crc : 0|8@1+ (1,0) [0|255] "" ECU
 SG_ counter : 8|4@1+ (1,0) [0|15] "" ECU
 SG_ a : 12|13@1- (0.07,3) [-280|285] "" ECU
 SG_ b : 25|15@1+ (0.013,-100) [-100|300] "" ECU
 SG_ c : 40|24@1- (1.7e-06,0.25) [-14|14] "" ECU

"""
_SYNTHETIC_ATTRIBUTES = "".join(
    f'BA_ "{a}" BO_ {i} {v};\n' for i, base, brs in ((1024, 250, 1), (1040, 200, 0))
    for a, v in (("GenMsgCycleTime", 2), ("E2EDataIDBase", base), ("BenchOnly", 1), ("VFrameFormat", 14),
                 ("CANFD_BRS", brs)))


def _synthetic_contract(tmp_dir) -> Contract:
    text = DBC_PATH.with_name("suspension_fd.dbc").read_text()
    at = text.index("\nCM_ ")
    path = tmp_dir / "synthetic_layouts.dbc"
    path.write_text(text[:at] + "\n" + _SYNTHETIC_MESSAGES + text[at:].rstrip("\n") + "\n" + _SYNTHETIC_ATTRIBUTES)
    return load_contract(path)


@pytest.mark.parametrize("spec", MESSAGES + FD.messages, ids=lambda m: f"{m.name}-{m.length}")
def test_integer_packing_gives_cantools_bits(spec: MessageSpec) -> None:
    """The little-endian fast path packs and unpacks exactly the bits cantools does, over random raw values."""
    _check_packing_against_cantools(spec, C if spec in MESSAGES else FD)


@pytest.mark.parametrize("spec", MESSAGES + FD.messages, ids=lambda m: f"{m.name}-{m.length}")
def test_generated_packer_rounds_and_saturates_as_signal_spec_raw(spec: MessageSpec) -> None:
    """Off-grid and out-of-range physical values (not strict) pack to SignalSpec.raw's integers, in cantools' bits."""
    _check_rounding_against_signal_spec(spec)


@pytest.mark.parametrize("name", ["SYNTH_64", "SYNTH_8"])
def test_generated_packer_on_layouts_neither_contract_has(name: str, tmp_path) -> None:
    """Offsets, non-decimal scales, off-grid limits, wide signals, 64 bytes, data IDs wrapping past 255."""
    contract = _synthetic_contract(tmp_path)
    spec = contract.by_name(name)
    assert any(s.offset for s in spec.signals) and any(s._steps_per_unit is None for s in spec.signals)
    _check_packing_against_cantools(spec, contract)
    _check_rounding_against_signal_spec(spec)
    values = {s.name: s.minimum for s in spec.signals}
    first = spec.signals[0]
    with pytest.raises(SignalRangeError, match=rf"^{name}\.{first.name} = 1000000\.0 outside \[{first.minimum}, "
                       rf"{first.maximum}\]"):
        encode(spec, values | {first.name: 1e6}, 0)
    assert encode(spec, values | {first.name: 1e6}, 0, strict=False) == encode(spec, values | {
        first.name: first.maximum}, 0)


def _check_packing_against_cantools(spec: MessageSpec, contract: Contract) -> None:
    assert spec.bits is not None and spec.packer is not None  # all Intel
    rng = random.Random(spec.frame_id)
    for _ in range(200):
        raw = {s.name: rng.randint(s.raw_min, s.raw_max) for s in spec.signals}
        counter = rng.randrange(spec.counter_modulus)
        values = {s.name: s.physical(raw[s.name]) for s in spec.signals}
        data = encode(spec, values, counter)
        reference = bytearray(spec.db_message.encode(raw | {"crc": 0, "counter": counter}, scaling=False,
                                                     strict=False))
        reference[0] = compute_profile2_crc(reference, spec.data_id(counter))
        assert data == bytes(reference)
        decoded = decode(spec.frame_id, data, last_counter=None, contract=contract)
        expected = spec.db_message.decode(data, scaling=False, decode_choices=False)
        assert decoded.ok and decoded.counter == counter
        assert decoded.values == {s.name: s.physical(expected[s.name]) for s in spec.signals}
    # every bit pattern of the payload, signed extremes included, reads as cantools reads it
    for _ in range(200):
        body = bytes(rng.getrandbits(8) for _ in range(spec.length))
        decoded = decode(spec.frame_id, body, last_counter=None, contract=contract)
        expected = spec.db_message.decode(body, scaling=False, decode_choices=False)
        assert decoded.counter == expected["counter"]
        assert decoded.values == {s.name: s.physical(expected[s.name]) for s in spec.signals}


def test_a_big_endian_signal_falls_back_to_cantools_packing(tmp_path) -> None:
    """A DBC with a Motorola signal still codes through cantools (no integer layout for it)."""
    text = DBC_PATH.read_text()
    motorola = text.replace(" SG_ accel_x : 16|16@1- ", " SG_ accel_x : 23|16@0- ")
    assert motorola != text
    path = tmp_path / "motorola.dbc"
    path.write_text(motorola)
    contract = load_contract(path)
    spec = contract.by_name("PLANT_IMU_ACCEL")
    assert spec.bits is None and contract.by_name("PLANT_IMU_RATES").bits is not None
    values = {"accel_x": -1.234, "accel_y": 0.5, "accel_z": 9.81}
    data = encode(spec, values, 5)
    decoded = decode(spec.frame_id, data, last_counter=4, contract=contract)
    assert decoded.ok and decoded.values == pytest.approx(values, abs=0.0005)
    assert spec.db_message.decode(data)["accel_x"] == pytest.approx(-1.234, abs=0.0005)


def _check_rounding_against_signal_spec(spec: MessageSpec) -> None:
    assert spec.packer is not None and "def pack(" in spec.packer.source
    rng = random.Random(7 * spec.frame_id + 1)
    for _ in range(200):
        values = {}
        for s in spec.signals:
            span = s.maximum - s.minimum
            values[s.name] = rng.uniform(s.minimum - 0.2 * span, s.maximum + 0.2 * span)
        counter = rng.randrange(spec.counter_modulus)
        raw = {s.name: s.raw(values[s.name]) for s in spec.signals}
        reference = bytearray(spec.db_message.encode(raw | {"crc": 0, "counter": counter}, scaling=False,
                                                     strict=False))
        reference[0] = compute_profile2_crc(reference, spec.data_id(counter))
        assert encode(spec, values, counter, strict=False) == bytes(reference)
    name = spec.signals[0].name
    with pytest.raises(SignalRangeError, match=rf"{spec.name}\.{name} is NaN"):
        encode(spec, {s.name: (float("nan") if s.name == name else s.minimum) for s in spec.signals}, 0,
               strict=False)
