"""Frames from values and values from frames, with AUTOSAR E2E Profile 2 protection.

Pure functions: :func:`encode` (values + counter -> 8 bytes with CRC), :func:`decode`
(bytes + last counter -> values + explicit validity, never raising on bad frames),
:func:`clamp` and :func:`quantize`. The only state lives in :class:`Transmitter`
(one alive counter per message) and :class:`Receiver` (last counter per frame ID and
invalid-frame statistics), in the spirit of opendbc's packer and parser.

Bit packing is cantools' (on raw integers), or, for a message whose signals are all little-endian,
integer shifts of the payload read as one number, in a function generated for the message
(:mod:`dbc.frame_packer`: the same bits, about half the time per frame each way). Scaling, range and
rounding are done from the contract so encode, decode and quantize agree exactly. The CRC is Profile 2's
CRC-8H2F as cantools' ``compute_profile2_crc`` defines it, computed table-driven (:mod:`dbc.e2e_crc`,
the same numbers), with the data ID ``(E2EDataIDBase + counter) & 0xFF`` taken from the DBC.

All values are physical, in the signal's DBC unit (SI: m/s, rad, A ...).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from cantools.database.errors import DecodeError

from .contract import COUNTER_SIGNAL, CRC_SIGNAL, Contract, MessageSpec, default_contract
from .e2e_crc import check_profile2_crc, compute_profile2_crc
from .errors import CodecError
from .frame_packer import RANGE_TOL, range_error
from .frame_validity import Decoded, Validity

__all__ = ["MAX_COUNTER_DELTA", "Decoded", "Receiver", "Transmitter", "Validity", "clamp", "decode", "encode",
           "quantize", "usable"]

_CRC = CRC_SIGNAL[0]
_COUNTER = COUNTER_SIGNAL[0]

FrameData = bytes | bytearray | memoryview


def _spec(spec_or_name: MessageSpec | str, contract: Contract | None) -> MessageSpec:
    if isinstance(spec_or_name, MessageSpec):
        return spec_or_name
    return (contract or default_contract()).by_name(spec_or_name)


def _check_names(spec: MessageSpec, values: Mapping[str, float], *, complete: bool) -> None:
    unknown = sorted(set(values) - set(spec.signal_names))
    if unknown:
        raise CodecError(f"{spec.name}: unknown signal(s) {unknown}")
    if complete:
        missing = [n for n in spec.signal_names if n not in values]
        if missing:
            raise CodecError(f"{spec.name}: missing signal(s) {missing}")


def encode(
    spec_or_name: MessageSpec | str,
    values: Mapping[str, float],
    counter: int,
    *,
    strict: bool = True,
    contract: Contract | None = None,
) -> bytes:
    """The 8-byte payload carrying ``values`` with alive ``counter`` and its Profile 2 CRC.

    Every payload signal must be given (crc and counter are written here). With
    ``strict`` a value outside its DBC range (or NaN/inf) raises :class:`SignalRangeError`;
    without it, values saturate to the range (NaN still raises: it has no nearest value).
    """
    spec = _spec(spec_or_name, contract)
    if not (isinstance(counter, int) and 0 <= counter < spec.counter_modulus):
        raise CodecError(f"{spec.name}: counter {counter!r} outside 0..{spec.counter_modulus - 1}")
    if len(values) != len(spec.signals) or not values.keys() >= spec.name_set:
        _check_names(spec, values, complete=True)  # raises, naming the unknown or missing signals
    packer = spec.packer
    if packer is not None:  # every signal little-endian: the message's generated function (dbc/frame_packer.py)
        return packer.pack(values, counter, strict)
    raw: dict[str, int] = {_CRC: 0, _COUNTER: counter}
    for name, lo, hi, offset, steps, scale, raw_lo, raw_hi in spec.packing:  # SignalSpec.raw, inlined
        v = float(values[name])
        tol = scale * RANGE_TOL  # a fraction of one raw step: decimal-scale float noise
        if not lo - tol <= v <= hi + tol and (strict or v != v):  # NaN fails the range too
            raise range_error(spec, name, values[name], strict)
        x = (lo if v < lo else hi if v > hi else v) - offset
        r = round(x * steps) if steps is not None else round(x / scale)
        raw[name] = raw_lo if r < raw_lo else raw_hi if r > raw_hi else r
    payload = bytearray(spec.db_message.encode(raw, scaling=False, strict=False))
    payload[0] = compute_profile2_crc(payload, spec.data_id(counter))
    return bytes(payload)


def clamp(spec_or_name: MessageSpec | str, values: Mapping[str, float], *,
          contract: Contract | None = None) -> tuple[dict[str, float], int]:
    """Saturate ``values`` (any subset of the payload signals) to their DBC ranges.

    Returns the clamped values and how many were changed. NaN becomes the in-range value
    nearest 0 and counts as clamped, so a node can always transmit and report it.
    """
    spec = _spec(spec_or_name, contract)
    if len(values) == len(spec.packing):  # all signals, as a node sends them: the generated function
        try:
            return spec.quantizer.clamp(values)
        except KeyError:
            pass  # a name the message lacks: the loop below says which
    out: dict[str, float] = {}
    n_clamped = 0
    for name, value in values.items():
        sig = spec.signal_or_none(name)
        if sig is None:
            _check_names(spec, values, complete=False)
        v = float(value)
        lo, hi = sig.minimum, sig.maximum
        c = lo if v < lo else hi if v > hi else (v if v == v else min(max(0.0, lo), hi))
        if c != v:  # NaN != anything, so NaN counts
            n_clamped += 1
        out[name] = c
    return out, n_clamped


def quantize(spec_or_name: MessageSpec | str, values: Mapping[str, float], *,
             contract: Contract | None = None) -> dict[str, float]:
    """The values a receiver would decode: saturated to range and rounded to the DBC grid.

    Equal to ``decode(encode(values)).values`` restricted to the given signals, without
    E2E, so an in-process loop can apply exactly the CAN quantization.
    """
    spec = _spec(spec_or_name, contract)
    if len(values) == len(spec.packing):  # all signals, as the in-process loop passes them (dbc/quantizer.py)
        try:
            return spec.quantizer.quantize(values)
        except KeyError:
            pass  # a name the message lacks: the loop below says which
    out: dict[str, float] = {}
    for name, value in values.items():  # one pass: this runs for every message of every in-process step
        sig = spec.signal_or_none(name)
        if sig is None:
            _check_names(spec, values, complete=False)
        v = float(value)
        out[name] = sig.physical(sig.raw(0.0 if math.isnan(v) else v))  # raw() saturates to the range
    return out


def _counter_validity(counter: int, last_counter: int | None, modulus: int) -> Validity:
    if last_counter is None:
        return Validity.OK
    if counter == last_counter:
        return Validity.COUNTER_REPEATED
    if counter != (last_counter + 1) % modulus:
        return Validity.COUNTER_SKIPPED
    return Validity.OK


def decode(frame_id: int, data: FrameData, *, last_counter: int | None, extended: bool = False,
           contract: Contract | None = None) -> Decoded:
    """Decode and validate one received frame; never raises on bad frames.

    ``last_counter`` is the counter of the previous accepted frame with this ID, or None
    for the first one (no counter check). ``extended`` tells a 29-bit ID frame, which
    is always unknown since the contract has standard IDs only.
    """
    spec = None if extended else (contract or default_contract()).find(frame_id)
    if spec is None:
        return Decoded(frame_id, None, validity=Validity.UNKNOWN_ID)
    payload = bytes(data)
    if len(payload) != spec.length:
        return Decoded(frame_id, spec.name, validity=Validity.BAD_LENGTH)
    packer = spec.packer
    if packer is not None:  # every signal little-endian: the message's generated function (cantools' numbers, tested)
        values, counter, in_range, crc_ok = packer.unpack(payload)
    else:
        try:
            raw = spec.db_message.decode(payload, scaling=False, decode_choices=False)
        except DecodeError:  # cannot happen at the right length; kept so decode never raises
            return Decoded(frame_id, spec.name, validity=Validity.BAD_LENGTH)
        counter = int(raw[_COUNTER])
        values = {}
        in_range = True
        for name, _lo, _hi, offset, steps, scale, raw_lo, raw_hi in spec.packing:  # SignalSpec.physical, inlined
            r = raw[name]
            values[name] = (r / steps if steps is not None else r * scale) + offset
            if not raw_lo <= r <= raw_hi:
                in_range = False
        crc_ok = check_profile2_crc(payload, spec.data_id(counter))
    if not crc_ok:
        return Decoded(frame_id, spec.name, values, counter, Validity.BAD_CRC)
    validity = _counter_validity(counter, last_counter, spec.counter_modulus)
    if not in_range:
        validity |= Validity.OUT_OF_RANGE
    return Decoded(frame_id, spec.name, values, counter, validity)


MAX_COUNTER_DELTA = 2
"""Largest counter advance a receiver still uses the frame at: 2 = one frame lost in between."""


def usable(decoded: Decoded, last_counter: int | None, max_delta: int = MAX_COUNTER_DELTA,
           counter_modulus: int = 16) -> bool:
    """Whether a receiver may use a frame's values: OK, or intact with a small counter jump.

    AUTOSAR E2E calls the second case OK-SOME-LOST: frames were lost before this one, but this one
    is fresh and intact. A repeat (duplicate, frozen counter) or a bigger jump is not usable.
    ``last_counter`` is the receiver's last counter before this frame (``Receiver.last_counter``);
    the modulus is Profile 2's (a 4-bit counter, 0..15).
    """
    if decoded.ok:
        return True
    if decoded.validity != Validity.COUNTER_SKIPPED or last_counter is None or decoded.counter is None:
        return False
    return (decoded.counter - last_counter) % counter_modulus <= max_delta


class Transmitter:
    """Builds frames for one node, holding one alive counter per message (starting at 0)."""

    def __init__(self, contract: Contract | None = None) -> None:
        self._contract = contract or default_contract()
        self._counters: dict[str, int] = {}

    def next_counter(self, name: str) -> int:
        """The counter the next frame of ``name`` will carry."""
        return self._counters.get(name, 0)

    def frame(self, name: str, values: Mapping[str, float], *, strict: bool = True) -> tuple[int, bytes]:
        """``(frame_id, payload)`` for ``values``; the counter advances only on success."""
        spec = self._contract.by_name(name)
        counter = self.next_counter(name)
        data = encode(spec, values, counter, strict=strict)
        self._counters[name] = (counter + 1) % spec.counter_modulus
        return spec.frame_id, data


class Receiver:
    """Validates received frames for one node, tracking the last counter per frame ID.

    The last counter is updated by every frame whose CRC is good (a skip re-synchronises,
    as AUTOSAR E2E does after a loss); invalid frames are counted per reason name.
    """

    def __init__(self, contract: Contract | None = None) -> None:
        self._contract = contract or default_contract()
        self._last: dict[int, int] = {}
        self.frames = 0
        self.invalid_frames = 0
        self.invalid_counts: dict[str, int] = {}

    def last_counter(self, frame_id: int) -> int | None:
        return self._last.get(frame_id)

    def reset(self, frame_id: int | None = None) -> None:
        """Forget the last counter (of one ID, or all), e.g. after a timeout."""
        if frame_id is None:
            self._last.clear()
        else:
            self._last.pop(frame_id, None)

    def receive(self, frame_id: int, data: FrameData, *, extended: bool = False) -> Decoded:
        """Decode one frame against the last counter of its ID, then update the state."""
        last = None if extended else self._last.get(frame_id)
        decoded = decode(frame_id, data, last_counter=last, extended=extended, contract=self._contract)
        self.frames += 1
        if decoded.counter is not None and Validity.BAD_CRC not in decoded.validity:
            self._last[frame_id] = decoded.counter
        if not decoded.ok:
            self.invalid_frames += 1
            for reason in decoded.validity.reasons:
                self.invalid_counts[reason] = self.invalid_counts.get(reason, 0) + 1
        return decoded
