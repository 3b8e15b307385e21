"""The typed, read-only records of the bus contract: signals, messages, the whole DBC.

:mod:`dbc.contract` builds them from ``suspension.dbc`` and checks every rule; here they are only
data with lookups and the raw/physical arithmetic every codec shares.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from .errors import UnknownMessageError
from .frame_packer import FramePacker, compile_packer
from .quantizer import Quantizer, compile_quantizer

__all__ = ["COUNTER_SIGNAL", "CRC_SIGNAL", "Contract", "MessageSpec", "SignalSpec"]

#: The data ID of AUTOSAR E2E Profile 2 is one byte.
_DATA_ID_MASK = 0xFF
#: AUTOSAR E2E Profile 2 fields: (signal name, start bit, bit length).
CRC_SIGNAL = ("crc", 0, 8)
COUNTER_SIGNAL = ("counter", 8, 4)


@dataclass(frozen=True)
class SignalSpec:
    """One payload signal as the DBC defines it.

    Physical value = raw * ``scale`` + ``offset``, in ``unit`` (SI). ``minimum`` and
    ``maximum`` are the DBC's physical limits; ``raw_min``/``raw_max`` are the same
    limits on the integer raw grid, which encoding never leaves.
    """

    name: str
    length: int
    is_signed: bool
    scale: float
    offset: float
    minimum: float
    maximum: float
    raw_min: int
    raw_max: int
    unit: str
    comment: str
    choices: tuple[tuple[int, str], ...] = ()
    _steps_per_unit: float | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        # Decimal scales (0.002, 1e-05) have integer inverses; dividing the raw integer by
        # that inverse is correctly rounded, so raw 1023 decodes to exactly 2.046 rather
        # than 1023 * 0.002 = 2.0460000000000003, and the DBC maximum is met exactly.
        inv = 1.0 / self.scale
        if abs(inv - round(inv)) < 1e-9 * inv:
            object.__setattr__(self, "_steps_per_unit", float(round(inv)))

    @property
    def resolution(self) -> float:
        """The smallest physical step of the signal (= ``scale``), in ``unit``."""
        return abs(self.scale)

    def physical(self, raw: int) -> float:
        """Physical value (``unit``) of the raw integer ``raw``."""
        if self._steps_per_unit is not None:
            return raw / self._steps_per_unit + self.offset
        return raw * self.scale + self.offset

    def raw(self, value: float) -> int:
        """Nearest raw integer to the physical ``value`` (not NaN), saturated to ``raw_min..raw_max``."""
        x = min(max(float(value), self.minimum), self.maximum) - self.offset
        r = round(x * self._steps_per_unit) if self._steps_per_unit is not None else round(x / self.scale)
        return min(max(r, self.raw_min), self.raw_max)


def _little_endian_bits(db_message: Any, names: tuple[str, ...]) -> tuple[tuple[int, int, int], ...] | None:
    """:attr:`MessageSpec.bits` from the cantools message; None unless every signal is little-endian."""
    if db_message is None or any(sig.byte_order != "little_endian" for sig in db_message.signals):
        return None
    out = []
    for name in names:
        sig = db_message.get_signal_by_name(name)
        out.append((sig.start, (1 << sig.length) - 1, 1 << (sig.length - 1) if sig.is_signed else 0))
    return tuple(out)


@dataclass(frozen=True)
class MessageSpec:
    """One message of the contract; ``signals`` excludes the E2E ``crc`` and ``counter``."""

    name: str
    frame_id: int
    length: int
    sender: str
    receivers: tuple[str, ...]
    cycle_time_s: float
    bench_only: bool
    data_id_base: int
    signals: tuple[SignalSpec, ...]
    comment: str
    counter_modulus: int
    db_message: Any = field(repr=False, compare=False)
    is_fd: bool = False
    """A CAN FD frame (``VFrameFormat`` StandardCAN_FD): python-can's ``is_fd``."""
    bitrate_switch: bool = False
    """An FD frame whose data phase runs at the contract's ``data_bitrate`` (``CANFD_BRS``)."""
    _by_name: Mapping[str, SignalSpec] = field(init=False, repr=False, compare=False)

    _names: tuple[str, ...] = field(init=False, repr=False, compare=False)
    name_set: frozenset[str] = field(init=False, repr=False, compare=False)
    """The payload signal names as a set (the codec's completeness check per frame)."""
    packing: tuple[tuple[str, float, float, float, float | None, float, int, int], ...] = field(
        init=False, repr=False, compare=False)
    """Per signal ``(name, minimum, maximum, offset, steps_per_unit or None, scale, raw_min, raw_max)``: the
    numbers :meth:`SignalSpec.raw` and :meth:`SignalSpec.physical` use, flat, for the codec's per-frame loops
    (attribute and method lookups were a third of a frame's encoding time)."""
    bits: tuple[tuple[str, float, float, float, float | None, float, int, int, int, int, int], ...] | None = field(
        init=False, repr=False, compare=False)
    """:attr:`packing`'s rows, each followed by ``(start bit, mask, sign bit or 0)`` in the payload read as one
    little-endian integer, when every signal of the message (E2E included) is little-endian (Intel): the
    numbers :attr:`packer` is generated from. None otherwise, and cantools packs."""
    packer: FramePacker | None = field(init=False, repr=False, compare=False)
    """:attr:`bits` compiled into one pack and one unpack function (:mod:`dbc.frame_packer`), or None with
    :attr:`bits`."""
    quantizer: Quantizer = field(init=False, repr=False, compare=False)
    """:attr:`packing` compiled into one clamp and one quantize function over all signals (:mod:`dbc.quantizer`),
    the in-process loop's path through :func:`dbc.codec.clamp` and :func:`dbc.codec.quantize`."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", MappingProxyType({s.name: s for s in self.signals}))
        object.__setattr__(self, "_names", tuple(s.name for s in self.signals))
        object.__setattr__(self, "name_set", frozenset(self._names))
        object.__setattr__(self, "packing", tuple(
            (s.name, s.minimum, s.maximum, s.offset, s._steps_per_unit, s.scale, s.raw_min, s.raw_max)
            for s in self.signals))
        bits = _little_endian_bits(self.db_message, self._names)
        object.__setattr__(self, "bits", None if bits is None else tuple(
            row + b for row, b in zip(self.packing, bits, strict=True)))
        object.__setattr__(self, "packer", None if bits is None else compile_packer(
            self, COUNTER_SIGNAL[1], COUNTER_SIGNAL[2]))
        object.__setattr__(self, "quantizer", compile_quantizer(self.name, self.packing))

    @property
    def signal_names(self) -> tuple[str, ...]:
        """Payload signal names in start-bit order."""
        return self._names

    def signal_or_none(self, name: str) -> SignalSpec | None:
        """The payload signal ``name``, or None (no exception: for per-frame hot paths)."""
        return self._by_name.get(name)

    @property
    def limits(self) -> dict[str, tuple[float, float, float]]:
        """``{signal: (minimum, maximum, scale)}`` in physical units."""
        return {s.name: (s.minimum, s.maximum, s.scale) for s in self.signals}

    def signal(self, name: str) -> SignalSpec:
        """The payload signal called ``name``; :class:`UnknownMessageError` if absent."""
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownMessageError(f"message {self.name} has no signal {name!r}") from None

    def data_id(self, counter: int) -> int:
        """The E2E Profile 2 data ID used with alive-counter value ``counter``."""
        return (self.data_id_base + counter) & _DATA_ID_MASK


@dataclass(frozen=True)
class Contract:
    """All messages of one DBC file, looked up by name or frame ID."""

    path: Path
    bitrate: int
    nodes: tuple[str, ...]
    messages: tuple[MessageSpec, ...]
    database: Any = field(repr=False, compare=False)
    data_bitrate: int | None = None
    """The CAN FD data phase's bit/s (``BaudrateCANFD``); None on a classic bus."""
    _by_name: Mapping[str, MessageSpec] = field(init=False, repr=False, compare=False)
    _by_id: Mapping[int, MessageSpec] = field(init=False, repr=False, compare=False)
    _by_signal: Mapping[str, SignalSpec] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_by_name", MappingProxyType({m.name: m for m in self.messages}))
        object.__setattr__(self, "_by_id", MappingProxyType({m.frame_id: m for m in self.messages}))
        signals: dict[str, SignalSpec] = {}
        for m in self.messages:  # the first message that carries a name defines it (E2E fields are in all)
            for s in m.signals:
                signals.setdefault(s.name, s)
        object.__setattr__(self, "_by_signal", MappingProxyType(signals))

    def __iter__(self) -> Iterator[MessageSpec]:
        return iter(self.messages)

    def __len__(self) -> int:
        return len(self.messages)

    def by_name(self, name: str) -> MessageSpec:
        """The message called ``name``; :class:`UnknownMessageError` if the DBC lacks it."""
        try:
            return self._by_name[name]
        except KeyError:
            raise UnknownMessageError(f"{self.path.name}: no message named {name!r}") from None

    def by_frame_id(self, frame_id: int) -> MessageSpec:
        """The message with ``frame_id``; :class:`UnknownMessageError` if the DBC lacks it."""
        try:
            return self._by_id[frame_id]
        except KeyError:
            raise UnknownMessageError(f"{self.path.name}: no message with ID 0x{frame_id:03X}") from None

    def find(self, frame_id: int) -> MessageSpec | None:
        """The message with ``frame_id``, or None (for receivers facing unknown traffic)."""
        return self._by_id.get(frame_id)

    @property
    def is_fd(self) -> bool:
        """Whether any message is a CAN FD frame (a node's bus must then be opened for FD)."""
        return any(m.is_fd for m in self.messages)

    def carrier(self, signal: str, sender: str | None = None) -> MessageSpec | None:
        """The first message (by frame ID) that carries ``signal``, sent by ``sender`` if given; None if none.

        Nodes find their sync and command messages by what they carry, not by name, so one DBC may
        spread the signals over eight classic frames and another pack them into three FD frames.
        """
        return next((m for m in self.messages if (sender is None or m.sender == sender)
                     and m.signal_or_none(signal) is not None), None)

    def messages_from(self, sender: str) -> tuple[MessageSpec, ...]:
        """Messages the node ``sender`` transmits, in frame-ID order."""
        return tuple(m for m in self.messages if m.sender == sender)

    def signal(self, name: str) -> SignalSpec:
        """The payload signal called ``name`` in whichever message carries it; UnknownMessageError if none."""
        try:
            return self._by_signal[name]
        except KeyError:
            raise UnknownMessageError(f"{self.path.name}: no message carries a signal {name!r}") from None

    def require(self, who: str, messages: Mapping[str, Iterable[str]] = MappingProxyType({}),
                signals: Iterable[str] = (), sender: str | None = None) -> None:
        """Refuse, in one line, a DBC that lacks what ``who`` needs, before the node joins a bus.

        ``messages`` maps each message the node sends or reads to the signals it must carry;
        ``signals`` must each be carried by some message (sent by anyone but ``sender``, if given).
        A node run with ``--dbc PATH`` calls this, so a trimmed or foreign DBC fails at start
        with the missing name, not on the first frame with a KeyError.
        """
        for name, needed in messages.items():
            if name not in self._by_name:
                raise UnknownMessageError(f"{self.path}: {who} needs message {name}, which this DBC lacks")
            have = set(self._by_name[name].signal_names)
            missing = [s for s in needed if s not in have]
            if missing:
                raise UnknownMessageError(f"{self.path}: {who} needs signal {name}.{missing[0]}, which this DBC "
                                          f"lacks" + (f" ({len(missing)} missing)" if len(missing) > 1 else ""))
        carried = {s for m in self.messages if sender is None or m.sender != sender for s in m.signal_names}
        for s in signals:
            if s not in carried:
                raise UnknownMessageError(f"{self.path}: {who} needs signal {s}, which no message of this DBC "
                                          "carries" + (f" (from a node other than {sender})" if sender else ""))

    @property
    def signal_names(self) -> frozenset[str]:
        """Every payload signal name of every message."""
        return frozenset(self._by_signal)

    def unit(self, name: str) -> str:
        """The DBC unit of signal ``name`` ('' for counts and flags)."""
        return self.signal(name).unit

    @property
    def cycle_rate_hz(self) -> float:
        """The rate of the fastest cyclic message (1 / GenMsgCycleTime): the bus's control and output rate."""
        return 1.0 / min(m.cycle_time_s for m in self.messages)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.messages)

    @property
    def frame_ids(self) -> tuple[int, ...]:
        return tuple(m.frame_id for m in self.messages)

    @property
    def bench_only(self) -> tuple[MessageSpec, ...]:
        """Messages that exist only on the test bench (sync and truth)."""
        return tuple(m for m in self.messages if m.bench_only)
