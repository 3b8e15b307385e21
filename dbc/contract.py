"""Typed, read-only view of ``suspension.dbc``: the single source of truth of the bus.

The file is parsed once with cantools (strict checks: no overlapping signals, every
signal fits its frame) and then checked against the rules every node relies on:

* standard 11-bit IDs; a classic frame is exactly 8 bytes, a CAN FD frame (``VFrameFormat``
  ``StandardCAN_FD``, bit-rate switch from ``CANFD_BRS``) one of FD's lengths (8, 12, ... 64 bytes),
  and a DBC with FD frames names its data-phase bit rate in the network attribute ``BaudrateCANFD``;
* AUTOSAR E2E Profile 2 layout in every message: ``crc`` 8 bit at start bit 0 and
  ``counter`` 4 bit at start bit 8 (the low nibble of byte 1), both little-endian;
* every message has exactly one sender that is a declared node, an explicit
  ``GenMsgCycleTime`` (ms) and ``E2EDataIDBase``, and may set ``BenchOnly``;
* the 16 data IDs of one message, ``(E2EDataIDBase + counter) & 0xFF``, never coincide
  with another message's, so a frame read under the wrong ID fails its CRC;
* every payload signal has a DBC minimum and maximum inside its representable range.

Anything else raises :class:`~dbc.errors.DbcFileError` with one line naming the file. The
records it returns (:class:`Contract`, :class:`MessageSpec`, :class:`SignalSpec`) live in
:mod:`dbc.contract_types` and are re-exported here.
Nothing here restates a message layout: the constants below are the Profile 2 rules
and the attribute names, which the file must follow.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import cantools

from .contract_types import COUNTER_SIGNAL, CRC_SIGNAL, Contract, MessageSpec, SignalSpec
from .errors import DbcFileError

__all__ = [
    "COUNTER_SIGNAL",
    "CRC_SIGNAL",
    "DBC_PATH",
    "E2E_SIGNALS",
    "Contract",
    "MessageSpec",
    "SignalSpec",
    "default_contract",
    "load_contract",
]

DBC_PATH: Path = Path(__file__).with_name("suspension.dbc")

E2E_SIGNALS: tuple[str, str] = (CRC_SIGNAL[0], COUNTER_SIGNAL[0])
#: Classic CAN payload length every message must have, in bytes.
FRAME_LENGTH = 8
#: CAN FD payload lengths a DLC can name (ISO 11898-1:2015); the E2E header needs 2 bytes, and below 8 bytes
#: an FD frame buys nothing here.
FD_FRAME_LENGTHS = (8, 12, 16, 20, 24, 32, 48, 64)

ATTR_CYCLE_TIME = "GenMsgCycleTime"
ATTR_DATA_ID_BASE = "E2EDataIDBase"
ATTR_BENCH_ONLY = "BenchOnly"
ATTR_BRS = "CANFD_BRS"
ATTR_DATA_BITRATE = "BaudrateCANFD"
_REQUIRED_DEFINITIONS = (ATTR_CYCLE_TIME, ATTR_DATA_ID_BASE, ATTR_BENCH_ONLY)
_EXPLICIT_PER_MESSAGE = (ATTR_CYCLE_TIME, ATTR_DATA_ID_BASE)

# Tolerance (in raw steps) when mapping a DBC min/max onto the integer raw grid:
# DBC files print decimal scales, so 2.046 / 0.002 is 1022.9999999999999.
_GRID_EPS = 1e-6


def _one_line(exc: BaseException, max_len: int = 300) -> str:
    """The reason of ``exc`` as printable text on one line (a garbage file's bytes must not reach the terminal)."""
    text = " ".join("".join(c if c.isprintable() else " " for c in str(exc)).split())
    text = text if len(text) <= max_len else text[: max_len - 3] + "..."
    return text or type(exc).__name__


def _parse(path: Path) -> Any:
    if not path.is_file():
        raise DbcFileError(f"{path}: DBC file not found")
    if path.stat().st_size == 0:
        raise DbcFileError(f"{path}: DBC file is empty")
    try:
        return cantools.database.load_file(path, database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises ParseError, ValueError, KeyError, Error...
        raise DbcFileError(f"{path}: invalid DBC: {_one_line(exc)}") from exc


def _attribute(message: Any, name: str) -> Any:
    attr = (message.dbc.attributes if message.dbc else {}).get(name)
    return None if attr is None else attr.value


def _check_e2e_field(path: Path, message: Any, spec: tuple[str, int, int]) -> None:
    name, start, length = spec
    try:
        sig = message.get_signal_by_name(name)
    except KeyError:
        raise DbcFileError(f"{path}: message {message.name} lacks the E2E signal {name!r}") from None
    if (sig.start, sig.length, sig.byte_order, sig.is_signed) != (start, length, "little_endian", False):
        raise DbcFileError(
            f"{path}: message {message.name}: E2E signal {name!r} must be {length} bit unsigned "
            f"little-endian at start bit {start} (Profile 2), found {sig.length} bit at {sig.start}"
        )


def _signal_spec(path: Path, message: Any, sig: Any) -> SignalSpec:
    where = f"{path}: signal {message.name}.{sig.name}"
    if sig.is_float or sig.is_multiplexer or sig.multiplexer_ids:
        raise DbcFileError(f"{where}: float and multiplexed signals are not supported")
    if sig.minimum is None or sig.maximum is None:
        raise DbcFileError(f"{where}: DBC minimum and maximum are required")
    scale, offset = float(sig.scale), float(sig.offset)
    if not scale > 0:
        raise DbcFileError(f"{where}: scale must be positive, found {scale}")
    lo, hi = (-(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1) if sig.is_signed else (0, (1 << sig.length) - 1)
    raw_min = math.ceil((sig.minimum - offset) / scale - _GRID_EPS)
    raw_max = math.floor((sig.maximum - offset) / scale + _GRID_EPS)
    if not lo <= raw_min <= raw_max <= hi:
        raise DbcFileError(
            f"{where}: range [{sig.minimum}, {sig.maximum}] is empty or not representable in "
            f"{sig.length} bit {'signed' if sig.is_signed else 'unsigned'} with scale {scale}"
        )
    choices = tuple(sorted((int(k), str(v)) for k, v in (sig.choices or {}).items()))
    return SignalSpec(
        name=sig.name, length=sig.length, is_signed=sig.is_signed, scale=scale, offset=offset,
        minimum=float(sig.minimum), maximum=float(sig.maximum), raw_min=raw_min, raw_max=raw_max,
        unit=sig.unit or "", comment=sig.comment or "", choices=choices,
    )


def _message_spec(path: Path, message: Any, nodes: tuple[str, ...]) -> MessageSpec:
    where = f"{path}: message {message.name}"
    if message.is_extended_frame or message.is_container:
        raise DbcFileError(f"{where}: only frames with standard IDs are allowed (no extended IDs, no containers)")
    if message.is_fd and message.length not in FD_FRAME_LENGTHS:
        raise DbcFileError(f"{where}: length {message.length} bytes; a CAN FD frame here is one of "
                           f"{', '.join(map(str, FD_FRAME_LENGTHS))} bytes")
    if not message.is_fd and message.length != FRAME_LENGTH:
        raise DbcFileError(f"{where}: length {message.length} bytes, every classic frame must be {FRAME_LENGTH}")
    if len(message.senders) != 1 or message.senders[0] not in nodes:
        raise DbcFileError(f"{where}: needs exactly one sender among the nodes {nodes}, found {message.senders}")
    for attr in _EXPLICIT_PER_MESSAGE:
        if _attribute(message, attr) is None:
            raise DbcFileError(f"{where}: attribute {attr} is not set")
    cycle_ms = int(_attribute(message, ATTR_CYCLE_TIME))
    if cycle_ms <= 0:
        raise DbcFileError(f"{where}: {ATTR_CYCLE_TIME} must be positive, found {cycle_ms}")
    bench = _attribute(message, ATTR_BENCH_ONLY)
    if bench is None:
        bench = message.dbc.attribute_definitions[ATTR_BENCH_ONLY].default_value
    _check_e2e_field(path, message, CRC_SIGNAL)
    _check_e2e_field(path, message, COUNTER_SIGNAL)
    signals = tuple(_signal_spec(path, message, s) for s in message.signals if s.name not in E2E_SIGNALS)
    receivers = sorted({r for s in message.signals for r in s.receivers if r in nodes})
    return MessageSpec(
        name=message.name, frame_id=message.frame_id, length=message.length, sender=message.senders[0],
        receivers=tuple(receivers), cycle_time_s=cycle_ms / 1000.0, bench_only=bool(int(bench or 0)),
        data_id_base=int(_attribute(message, ATTR_DATA_ID_BASE)), signals=signals,
        comment=message.comment or "", counter_modulus=1 << COUNTER_SIGNAL[2], db_message=message,
        is_fd=bool(message.is_fd), bitrate_switch=bool(message.is_fd) and _bitrate_switch(message),
    )


def _bitrate_switch(message: Any) -> bool:
    """``CANFD_BRS`` of an FD message (Vector's ENUM "0","1", or an INT); switched unless it says 0."""
    definition = message.dbc.attribute_definitions.get(ATTR_BRS) if message.dbc else None
    value = _attribute(message, ATTR_BRS)
    if value is None:
        value = definition.default_value if definition is not None else "1"
    if definition is not None and definition.type_name == "ENUM" and isinstance(value, int):
        value = definition.choices[value]  # cantools gives an ENUM's index
    return str(value).strip() != "0"


def _check_data_ids(path: Path, messages: tuple[MessageSpec, ...]) -> None:
    owner: dict[int, str] = {}
    for m in messages:
        for c in range(m.counter_modulus):
            other = owner.setdefault(m.data_id(c), m.name)
            if other != m.name:
                raise DbcFileError(f"{path}: E2E data IDs of {other} and {m.name} overlap (check {ATTR_DATA_ID_BASE})")


def load_contract(path: str | Path = DBC_PATH) -> Contract:
    """Parse and check the DBC at ``path``; :class:`DbcFileError` if it breaks a rule."""
    path = Path(path)
    db = _parse(path)
    definitions = db.dbc.attribute_definitions if db.dbc else {}
    for name in _REQUIRED_DEFINITIONS:
        if name not in definitions:
            raise DbcFileError(f"{path}: attribute definition BA_DEF_ BO_ {name!r} is missing")
    bitrate = db.buses[0].baudrate if db.buses else None
    if not bitrate:
        raise DbcFileError(f"{path}: network attribute Baudrate is missing")
    nodes = tuple(n.name for n in db.nodes)
    if not db.messages:
        raise DbcFileError(f"{path}: no messages")
    messages = tuple(sorted((_message_spec(path, m, nodes) for m in db.messages), key=lambda m: m.frame_id))
    _check_data_ids(path, messages)
    data_bitrate = db.dbc.attributes.get(ATTR_DATA_BITRATE) if db.dbc else None
    data_bitrate = None if data_bitrate is None else int(data_bitrate.value)
    if data_bitrate is None and ATTR_DATA_BITRATE in definitions:
        data_bitrate = int(definitions[ATTR_DATA_BITRATE].default_value or 0) or None
    if data_bitrate is not None and data_bitrate <= 0:
        raise DbcFileError(f"{path}: network attribute {ATTR_DATA_BITRATE} must be a positive bit/s, "
                           f"found {data_bitrate}")
    if data_bitrate is None and any(m.bitrate_switch for m in messages):
        raise DbcFileError(f"{path}: FD messages switch the bit rate, but the network attribute "
                           f"{ATTR_DATA_BITRATE} (the data phase's bit/s) is missing")
    return Contract(path=path, bitrate=int(bitrate), nodes=nodes, messages=messages, database=db,
                    data_bitrate=data_bitrate)


@functools.lru_cache(maxsize=1)
def default_contract() -> Contract:
    """The project's contract, ``suspension.dbc``, parsed once per process."""
    return load_contract(DBC_PATH)
