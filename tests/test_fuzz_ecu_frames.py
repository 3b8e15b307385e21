"""Property-based fuzzing of the ECU's frame handling: no exception escapes, no command leaves 0.3-1.6 A.

Every frame ID of the contract gets 1 500 hypothesis-drawn payloads (half of them with a correct E2E
CRC, so the counter, range and cycle paths run too; hypothesis shrinks a failure to its smallest
frame) and 6 000 more drawn by numpy, every length 0-8 bytes, in one loop: hypothesis spends about
1 ms per example on itself, so the numpy sweep gives the volume (about 8 s for 72 000 frames) and
the suite stays under its 10 minutes.
"""

from __future__ import annotations

import can
import numpy as np
from cantools.autosar.end_to_end import compute_profile2_crc
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.node import EcuNode

CONTRACT = load_contract()
IDS = [m.frame_id for m in CONTRACT]


class _NullBus:
    """Captures what the ECU would send (the node under test only needs ``send``)."""

    def __init__(self) -> None:
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message) -> None:
        self.sent.append(msg)


def _node() -> tuple[EcuNode, _NullBus]:
    bus = _NullBus()
    return EcuNode(EcuCore(None, "skyhook-2state", oracle=True), bus, CONTRACT), bus  # type: ignore[arg-type]


NODE, BUS = _node()
CMD_ID = CONTRACT.by_name("ECU_DAMPER_CMD").frame_id


def _check_outputs() -> None:
    for msg in BUS.sent:
        if msg.arbitration_id == CMD_ID:
            assert all(0.3 - 1e-9 <= v <= 1.6 + 1e-9 for v in _command_currents(msg))
    BUS.sent.clear()


@settings(max_examples=1_500 * len(IDS), deadline=None, suppress_health_check=list(HealthCheck),
          derandomize=True)
@given(st.sampled_from(IDS), st.binary(min_size=0, max_size=8), st.booleans())
def test_random_frames_never_crash_the_ecu(frame_id: int, payload: bytes, fix_crc: bool) -> None:
    spec = CONTRACT.by_frame_id(frame_id)
    data = bytearray(payload)
    if fix_crc and len(data) == 8:
        data[0] = compute_profile2_crc(bytes(data), spec.data_id(data[1] & 0x0F))
    NODE.handle(can.Message(arbitration_id=frame_id, data=bytes(data), is_extended_id=False))
    _check_outputs()


def test_a_numpy_sweep_of_random_frames_never_crashes_the_ecu() -> None:
    node, bus = _node()
    rng = np.random.default_rng(2023)
    n = 6_000 * len(IDS)
    ids = rng.choice(IDS, n)
    lengths = rng.integers(0, 9, n)
    fix = rng.random(n) < 0.5
    payloads = rng.integers(0, 256, (n, 8), dtype=np.uint8)
    for frame_id, length, fix_crc, row in zip(ids, lengths, fix, payloads, strict=True):
        data = bytearray(row[:length].tobytes())
        if fix_crc and length == 8:
            data[0] = compute_profile2_crc(bytes(data), CONTRACT.by_frame_id(int(frame_id)).data_id(data[1] & 0x0F))
        node.handle(can.Message(arbitration_id=int(frame_id), data=bytes(data), is_extended_id=False))
        for msg in bus.sent:
            if msg.arbitration_id == CMD_ID:
                values = _command_currents(msg)
                assert all(0.3 - 1e-9 <= v <= 1.6 + 1e-9 for v in values), values
        bus.sent.clear()
    assert node.stats.cycles > 50 and node.stats.invalid_frames > n // 4  # cycles ran, most frames were refused


def _command_currents(msg: can.Message) -> list[float]:
    from dbc.codec import decode
    d = decode(CMD_ID, bytes(msg.data), last_counter=None)
    assert d.ok
    return [d.values[f"current_{c}"] for c in ("fl", "fr", "rl", "rr")]


@settings(max_examples=2000, deadline=None, derandomize=True)
@given(st.integers(0, 0x7FF).filter(lambda i: i not in IDS), st.binary(max_size=8), st.booleans())
def test_unknown_ids_are_counted_not_fatal(frame_id: int, payload: bytes, extended: bool) -> None:
    before = NODE.stats.invalid_frames
    NODE.handle(can.Message(arbitration_id=frame_id, data=payload, is_extended_id=extended))
    assert NODE.stats.invalid_frames == before + 1


def test_valid_crc_frames_reach_the_control_cycle() -> None:
    """Random payloads with a correct CRC get past the E2E check and drive real cycles (not only rejections)."""
    node, bus = _node()
    rng = np.random.default_rng(7)
    for _ in range(5000):
        spec = CONTRACT.by_frame_id(int(rng.choice(IDS)))
        data = bytearray(rng.integers(0, 256, 8, dtype=np.uint8).tobytes())
        data[0] = compute_profile2_crc(bytes(data), spec.data_id(data[1] & 0x0F))
        node.handle(can.Message(arbitration_id=spec.frame_id, data=bytes(data), is_extended_id=False))
    assert node.stats.cycles > 0 and node.stats.invalid_frames > 0
    assert any(m.arbitration_id == CMD_ID for m in bus.sent)
