"""Road families: what a road spec's name stands for, and the registry every family joins.

A family is a frozen parameter dataclass (a :class:`~plant.roads.iso8608.GridLayout` subclass with a
``build(length_m)`` method) plus a one-line summary. Its fields are the spec's parameters, in SI units
named by their suffix (``_m``, ``_deg``), so ``waves:wavelength_m=12,amplitude_m=0.02`` is
``Waves(wavelength_m=12.0, amplitude_m=0.02)``. A family may fix some fields by its name (a *preset*:
``iso8608-C`` is the ISO 8608 road with class C's mean roughness); those cannot be set in a spec.

Each family module registers its families when it is imported; :mod:`plant.roads.registry` imports
them all. Adding a road family is one module that calls :func:`register`, named in the registry.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from plant.errors import RoadError

#: Grid fields every family takes (from GridLayout); listed once by ``plant roads list``.
LAYOUT_FIELDS = ("dx_m", "dy_m", "half_width_m", "lead_in_m", "taper_m")


@dataclass(frozen=True)
class Family:
    """One road family: its spec name, its parameter class and what it is."""

    name: str
    params: type
    summary: str
    preset: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "preset", MappingProxyType(dict(self.preset)))

    def parameters(self) -> dict[str, Any]:
        """The settable parameters and their defaults, own fields first, then the grid's."""
        defaults = {f.name: f.default for f in dataclasses.fields(self.params)
                    if f.name != "name" and f.name not in self.preset}
        own = {k: v for k, v in defaults.items() if k not in LAYOUT_FIELDS}
        return own | {k: defaults[k] for k in LAYOUT_FIELDS if k in defaults}

    def types(self) -> dict[str, type]:
        """The type of each settable parameter (float, int, bool or str)."""
        hints = typing.get_type_hints(self.params)
        return {k: hints[k] for k in self.parameters()}

    def make(self, values: Mapping[str, Any]) -> Any:
        """The parameter object: preset, then ``values``; a bad combination raises RoadError."""
        return self.params(name=self.name, **self.preset, **values)

    @property
    def seeded(self) -> bool:
        """Whether the family is random (has a ``seed`` parameter)."""
        return "seed" in self.parameters()


_FAMILIES: dict[str, Family] = {}


def register(family: Family) -> Family:
    """Make ``family`` known by its name (case-insensitive); a second family of that name is a bug."""
    key = family.name.lower()
    if key in _FAMILIES:
        raise ValueError(f"road family {family.name!r} registered twice")
    _FAMILIES[key] = family
    return family


def get(name: str) -> Family:
    """The family called ``name`` (any case); RoadError with the valid names if there is none."""
    try:
        return _FAMILIES[name.strip().lower()]
    except KeyError:
        raise RoadError(f"unknown road family '{name}'") from None


def find(name: str) -> Family | None:
    """The family called ``name`` (any case), or None."""
    return _FAMILIES.get(name.strip().lower())


def names() -> tuple[str, ...]:
    """Every registered family, in registration order."""
    return tuple(f.name for f in _FAMILIES.values())
