"""One generated clamp and quantize function per message: the in-process closed loop's hot path.

An in-process run (plant and ECU in one process, ``rig/bench/closed_loop.py``) passes every value the
frames would carry through :func:`dbc.codec.clamp` (the plant saturates a sensor at its full scale) and
:func:`dbc.codec.quantize` (the receiver sees the DBC's grid): 8 messages a step, some 60 signals. The
generic loops look up each signal's spec and call two of its methods per value: under cProfile a
fifth of a 30 s closed-loop run (the runs of tuning, the comfort evaluation and the guard sweep). The
functions below quantize a step's 9 plant messages in 44-85 us where the loops took 105-178 us (a
loaded machine, tight loop); a whole 30 s run got about 7 % faster (two interleaved pairs, noisy).
As :mod:`dbc.frame_packer` does
for packing, this module writes each message's two functions once, with its numbers in the source
(every float written with ``repr``, which reads back to the same double), and compiles them: the same
operations in the same order as :meth:`SignalSpec.raw` and :meth:`SignalSpec.physical`, so the same
doubles (``tests/test_quantizer.py`` compares them with the generic loops on every signal).

They take the complete set of a message's signals; :mod:`dbc.codec` uses them when a mapping has
exactly as many entries as the message has signals and falls back to its loops otherwise (a subset, or
a name the message does not have, which the loops report).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .frame_packer import physical_source, raw_source

__all__ = ["Quantizer", "compile_quantizer"]

Row = tuple[str, float, float, float, float | None, float, int, int]
""":attr:`MessageSpec.packing`'s row: name, minimum, maximum, offset, steps per unit or None, scale,
raw minimum, raw maximum."""


@dataclass(frozen=True)
class Quantizer:
    """A message's generated functions over all of its signals.

    ``clamp(values)`` returns ``(saturated values, how many changed)``, NaN becoming the in-range value
    nearest 0 (and counted); ``quantize(values)`` returns the values a receiver would decode, NaN as 0.
    Both raise KeyError when a signal is missing.
    """

    clamp: Callable[[Mapping[str, float]], tuple[dict[str, float], int]]
    quantize: Callable[[Mapping[str, float]], dict[str, float]]
    source: str
    """The generated source, for reading and for tests."""


def _clamp_lines(rows: tuple[Row, ...]) -> list[str]:
    lines = ["def clamp(values):", "    n = 0"]
    items = []
    for k, (name, lo, hi, *_rest) in enumerate(rows):
        nan_value = min(max(0.0, lo), hi)
        lines += [
            f"    v = float(values[{name!r}])",
            f"    c{k} = {lo!r} if v < {lo!r} else {hi!r} if v > {hi!r} else (v if v == v else {nan_value!r})",
            f"    if c{k} != v:",  # NaN != anything, so NaN counts
            "        n += 1",
        ]
        items.append(f"{name!r}: c{k}")
    lines.append("    return {" + ", ".join(items) + "}, n")
    return lines


def _quantize_lines(rows: tuple[Row, ...]) -> list[str]:
    lines = ["def quantize(values):"]
    items = []
    for k, (name, lo, hi, offset, steps, scale, raw_lo, raw_hi) in enumerate(rows):
        scaled, physical = raw_source("x", steps, scale), physical_source("r", steps, scale)
        lines += [  # SignalSpec.raw, then SignalSpec.physical, with the codec's NaN -> 0
            f"    v = float(values[{name!r}])",
            "    if v != v:",
            "        v = 0.0",
            f"    x = ({lo!r} if v < {lo!r} else {hi!r} if v > {hi!r} else v) - {offset!r}",
            f"    r = {scaled}",
            f"    if r < {raw_lo}:",
            f"        r = {raw_lo}",
            f"    elif r > {raw_hi}:",
            f"        r = {raw_hi}",
            f"    q{k} = {physical} + {offset!r}",
        ]
        items.append(f"{name!r}: q{k}")
    lines.append("    return {" + ", ".join(items) + "}")
    return lines


def compile_quantizer(message_name: str, rows: tuple[Row, ...]) -> Quantizer:
    """The clamp and quantize functions of a message from its :attr:`MessageSpec.packing` rows."""
    source = "\n".join([*_clamp_lines(rows), "", *_quantize_lines(rows)]) + "\n"
    namespace: dict[str, Any] = {}
    exec(compile(source, f"<quantizer {message_name}>", "exec"), namespace)  # the DBC's numbers only
    return Quantizer(clamp=namespace["clamp"], quantize=namespace["quantize"], source=source)
