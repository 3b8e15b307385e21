"""One generated pack and unpack function per little-endian message: the codec's hot path.

The bench codes about 24 frames a step (8 out of the plant, 3 out of the ECU, each read once more by its
receiver), so a frame's cost is paid a few thousand times a simulated second. A loop over
:attr:`MessageSpec.bits` spends most of its time unpacking each signal's row of constants and on branches
that are the same for every frame of a message (is there an offset, is the signal signed). As
:func:`collections.namedtuple` and :mod:`dataclasses` do, this module writes each message's function once,
with its constants in the source, and compiles it: the same arithmetic on the same numbers (every float
is written with ``repr``, which reads back to the same double), in about half the time per frame
(``tests/test_dbc_codec.py`` compares every bit with cantools' packing).

Only the message's own numbers go into the source (floats, integers and the signal names as string
literals, all from the parsed DBC); nothing a frame carries is ever compiled.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from .e2e_crc import check_profile2_crc, compute_profile2_crc
from .errors import SignalRangeError

__all__ = ["FramePacker", "compile_packer", "physical_source", "range_error", "raw_source"]

RANGE_TOL = 1e-6
"""Range tolerance as a fraction of one raw step, absorbing decimal-scale float noise (the codec's, both paths)."""


@dataclass(frozen=True)
class FramePacker:
    """A message's generated functions.

    ``pack(values, counter, strict)`` returns the payload with its CRC; a value outside its range raises
    :class:`SignalRangeError` when ``strict``, else saturates (NaN always raises: it has no nearest value).
    ``unpack(payload)`` returns ``(values, counter, in_range, crc_ok)`` for a payload of the right length.
    """

    pack: Callable[[Mapping[str, float], int, bool], bytes]
    unpack: Callable[[bytes], tuple[dict[str, float], int, bool, bool]]
    source: str
    """The generated source, for reading and for tests."""


def raw_source(shifted: str, steps: float | None, scale: float) -> str:
    """Source of the nearest raw integer to ``shifted`` (the value less the offset), as :meth:`SignalSpec.raw`
    computes it: times the whole steps per unit where the scale has them, else over the scale."""
    return f"round(({shifted}) * {steps!r})" if steps is not None else f"round(({shifted}) / {scale!r})"


def physical_source(raw: str, steps: float | None, scale: float) -> str:
    """Source of the physical value of ``raw`` before the offset, as :meth:`SignalSpec.physical` computes it."""
    return f"{raw} / {steps!r}" if steps is not None else f"{raw} * {scale!r}"


def _pack_lines(bits: tuple, length: int, data_id_base: int, counter_start: int) -> list[str]:
    lines = ["def pack(values, counter, strict):", f"    word = counter << {counter_start}"]
    for name, lo, hi, offset, steps, scale, raw_lo, raw_hi, start, mask, _sign in bits:
        tol = scale * RANGE_TOL
        shifted = f"x - {offset!r}" if offset else "x"
        scaled = raw_source(shifted, steps, scale)
        lines += [
            f"    x = float(values[{name!r}])",
            f"    if not {lo - tol!r} <= x <= {hi + tol!r}:",  # NaN fails too
            "        if strict or x != x:",
            f"            raise RANGE_ERROR({name!r}, values[{name!r}], strict)",
            f"        x = {lo!r} if x < {lo!r} else {hi!r}",
            f"    elif x < {lo!r}:",
            f"        x = {lo!r}",
            f"    elif x > {hi!r}:",
            f"        x = {hi!r}",
            f"    r = {scaled}",
            f"    word |= (({raw_lo} if r < {raw_lo} else {raw_hi} if r > {raw_hi} else r) & {mask}) << {start}",
        ]
    lines += [  # byte 0 of the word is still 0: the CRC's place, which the CRC does not cover
        f"    body = word.to_bytes({length}, 'little')",
        f"    return bytes((CRC(body, ({data_id_base} + counter) & 255),)) + body[1:]",
    ]
    return lines


def _unpack_lines(bits: tuple, data_id_base: int, counter_start: int, counter_mask: int) -> list[str]:
    lines = ["def unpack(payload):", "    word = int.from_bytes(payload, 'little')",
             f"    counter = (word >> {counter_start}) & {counter_mask}", "    in_range = True"]
    items = []
    for k, (name, _lo, _hi, offset, steps, scale, raw_lo, raw_hi, start, mask, sign) in enumerate(bits):
        lines.append(f"    r{k} = (word >> {start}) & {mask}")
        if sign:
            lines += [f"    if r{k} & {sign}:", f"        r{k} -= {sign << 1}"]
        lines += [f"    if not {raw_lo} <= r{k} <= {raw_hi}:", "        in_range = False"]
        physical = physical_source(f"r{k}", steps, scale)
        items.append(f"{name!r}: {physical} + {offset!r}" if offset else f"{name!r}: {physical}")
    lines.append("    return {" + ", ".join(items) + f"}}, counter, in_range, CRC_OK(payload, ({data_id_base} "
                 "+ counter) & 255)")
    return lines


class Message(Protocol):
    """What the generator reads of a :class:`~dbc.contract_types.MessageSpec` (which builds its packer)."""

    name: str
    length: int
    data_id_base: int
    bits: tuple | None

    def signal(self, name: str) -> Any: ...


def range_error(message: Message, name: str, value: Any, strict: bool) -> SignalRangeError:
    """The error for signal ``name`` = ``value`` outside its range (strict), or NaN (not strict)."""
    if not strict:
        return SignalRangeError(f"{message.name}.{name} is NaN")
    sig = message.signal(name)
    text = f"{message.name}.{name} = {value!r} outside [{sig.minimum}, {sig.maximum}] {sig.unit}"
    return SignalRangeError(text.rstrip())


def compile_packer(message: Message, counter_start: int, counter_bits: int) -> FramePacker:
    """The pack and unpack functions of ``message`` from its :attr:`MessageSpec.bits` rows (which must be set)."""
    bits = message.bits
    if bits is None:
        raise ValueError(f"{message.name}: not every signal is little-endian; cantools packs it")
    lines = [*_pack_lines(bits, message.length, message.data_id_base, counter_start), "",
             *_unpack_lines(bits, message.data_id_base, counter_start, (1 << counter_bits) - 1)]
    source = "\n".join(lines) + "\n"
    namespace: dict[str, Any] = {"CRC": compute_profile2_crc, "CRC_OK": check_profile2_crc,
                                 "RANGE_ERROR": functools.partial(range_error, message)}
    exec(compile(source, f"<packer {message.name}>", "exec"), namespace)  # the DBC's numbers only, not a frame's
    return FramePacker(pack=namespace["pack"], unpack=namespace["unpack"], source=source)
