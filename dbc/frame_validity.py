"""What a receiver learns from one frame: its values and why it must not be used (explicit validity).

Kept apart from the codec (:mod:`dbc.codec`) so the types every receiver gates on stay small and
readable; the codec re-exports both.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

__all__ = ["Decoded", "Validity"]


class Validity(enum.Flag):
    """Why a received frame must not be used; ``OK`` (no flag) means usable."""

    OK = 0
    UNKNOWN_ID = enum.auto()
    BAD_LENGTH = enum.auto()
    BAD_CRC = enum.auto()
    COUNTER_REPEATED = enum.auto()
    COUNTER_SKIPPED = enum.auto()
    OUT_OF_RANGE = enum.auto()

    @property
    def reasons(self) -> tuple[str, ...]:
        """Names of the set flags, e.g. ``("BAD_CRC",)``; empty for OK."""
        return tuple(f.name for f in self if f.name)


_NO_VALUES: Mapping[str, float] = MappingProxyType({})


class Decoded(NamedTuple):
    """The result of decoding one frame.

    ``values`` are physical floats of the payload signals (empty when the ID is unknown
    or the length wrong). They are filled even for an invalid frame, for logging only:
    gate every use on :attr:`ok`. After BAD_CRC no counter or range check is made,
    since the content is not trustworthy. A named tuple: every receiver builds one per frame,
    and a tuple costs a third of a frozen dataclass's construction.
    """

    frame_id: int
    name: str | None
    values: Mapping[str, float] = _NO_VALUES
    counter: int | None = None
    validity: Validity = Validity.OK

    @property
    def ok(self) -> bool:
        return self.validity == Validity.OK
