"""The road spec every command takes: ``FAMILY[:KEY=VALUE,...]`` or a path to an OpenCRG file.

    cleats                          the thesis's cleats, as they are
    iso8608-C:seed=3                a class-C random road, another realisation
    waves:wavelength_m=12,amplitude_m=0.02
    mixed:seed=7,segment_m=50,families=waves+bump+iso8608-D
    measured/belgian_block.crg      any .crg (or any other existing file)

Names match in any case. Values are typed by the family's parameter (float, int, bool, text); a
list value (``families``) joins its items with ``+``, since ``,`` separates parameters. A spec that
names no family and no file gets one line with the closest names ("did you mean"), a parameter the
family lacks one line with its parameters.
"""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import plant.roads.mixed  # noqa: F401  (it imports, and so registers, every road family)
from plant.errors import RoadError
from plant.roads import family as families


@dataclass(frozen=True)
class RoadSpec:
    """A parsed spec: a family and its parameter values, or a file."""

    text: str
    family: families.Family | None = None
    values: dict[str, Any] = field(default_factory=dict)
    path: Path | None = None


def _suggest(word: str, choices: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(word.lower(), [c.lower() for c in choices], n=3, cutoff=0.6)
    by_lower = {c.lower(): c for c in choices}
    return f"did you mean {' or '.join(by_lower[c] for c in close)}? " if close else ""


def _value(spec: str, fam: families.Family, key: str, text: str) -> Any:
    kind = fam.types()[key]
    where = f"road '{spec}': {key}={text}"
    if kind is bool:
        low = text.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise RoadError(f"{where} is not true or false")
    if kind is int:
        try:
            return int(text, 0)
        except ValueError:
            raise RoadError(f"{where} is not a whole number") from None
    if kind is float:
        try:
            v = float(text)
        except ValueError:
            raise RoadError(f"{where} is not a number") from None
        if not math.isfinite(v):
            raise RoadError(f"{where} is not finite")
        return v
    return text.strip()


def parse_road_spec(spec: str | os.PathLike[str]) -> RoadSpec:
    """The family and parameters ``spec`` names, or the file it points to."""
    text = os.fspath(spec).strip()
    head, colon, rest = text.partition(":")
    fam = families.find(head)
    if fam is None:
        if text.lower().endswith(".crg") or Path(text).expanduser().is_file():
            return RoadSpec(text, path=Path(text).expanduser())
        raise RoadError(f"unknown road '{text}': {_suggest(head, families.names())}use a family "
                        f"({', '.join(families.names())}), optionally with parameters (FAMILY:KEY=VALUE,...; "
                        "'plant roads list' shows them), or a path to a .crg file")
    values: dict[str, Any] = {}
    params = fam.parameters()
    for part in (p.strip() for p in rest.split(",")) if colon else ():
        if not part:
            continue
        key, eq, value = (s.strip() for s in part.partition("="))
        if not eq or not key:
            raise RoadError(f"road '{text}': '{part}' is not KEY=VALUE")
        if key not in params:
            fixed = f" ({key} is fixed by the name {fam.name})" if key in fam.preset else ""
            raise RoadError(f"road '{text}': {fam.name} has no parameter '{key}'{fixed}; "
                            f"{_suggest(key, tuple(params))}its parameters: {', '.join(params)}")
        values[key] = _value(text, fam, key, value)
    return RoadSpec(text, family=fam, values=values)
