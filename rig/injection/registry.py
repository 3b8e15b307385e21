"""The registry of injected fault kinds: each kind is one module in :mod:`rig.injection.kinds`.

Why a registry (like python-can's interfaces or the ECU's control laws): a new way of breaking the
bus is one module that says what it is (its name, the counter it increments, its options, its help
line) and what it does to a frame, plus its test. The spec parser, the frame stage, the flood node
and ``rig inject --help`` all read the kinds from here; none of them names a kind.

Two families: a :class:`ProxyKind` acts on frames passing the proxy (drop, delay, ...); a
:class:`NodeKind` is a third node that sends frames of its own (flood, spoof). Every method is pure:
frame, state and a seeded ``random.Random`` in, frames out, so each transform is provable in a test.
"""

from __future__ import annotations

import random
from typing import Any, ClassVar, NamedTuple

from dbc.contract import Contract
from dbc.errors import DbcError

__all__ = ["FaultKind", "NodeKind", "Output", "ProxyKind", "UnknownKindError", "get", "names", "register"]


class Output(NamedTuple):
    """One frame a stage emits: send it at ``due_time`` (on the clock of the ``t`` given to the stage)."""

    due_time: float
    frame_id: int
    data: bytes


class UnknownKindError(DbcError, KeyError):
    """No kind of that name is registered."""


class FaultKind:
    """What every kind states about itself; subclasses set the class attributes."""

    name: ClassVar[str]
    verb: ClassVar[str]
    """The counter it increments when it acts on a frame (``dropped``, ``sent`` ...)."""
    options: ClassVar[tuple[str, ...]]
    """CLI keys of its own, besides the ``start``, ``stop`` and ``seed`` every kind takes."""
    help: ClassVar[str]
    example: ClassVar[str]
    target: ClassVar[str] = "message"
    """``message``: an optional MESSAGE (none: every message); ``signal``: MESSAGE.SIGNAL required;
    ``none``: the kind sends its own frames and takes no target."""

    def check(self, spec: Any) -> str | None:
        """A problem with ``spec`` particular to this kind, or None."""
        return None


class ProxyKind(FaultKind):
    """A fault applied to the frames that pass the proxy."""

    decodes: ClassVar[bool] = False
    """True: the stage decodes the frame (values, counter) before :meth:`apply`; frames that are not
    contract frames or are corrupt already pass untouched (a sender's fault cannot repair them)."""

    def new_state(self, spec: Any) -> Any:
        """The little state this fault keeps while it runs (None if it needs none)."""
        return None

    def window_opened(self, spec: Any, state: Any) -> Any:
        """The state when the fault's window opens (again); default: unchanged."""
        return state

    def release(self, state: Any, item: Output) -> list[Output] | None:
        """Frames to send instead of ``item`` before anything else is decided, or None (reorder's held frame)."""
        return None

    def applies_to(self, item: Output) -> bool:
        """Whether the fault can act on ``item`` at all (a frame without data has no bit to flip)."""
        return True

    def observe(self, spec: Any, state: Any, item: Output, values: dict[str, float], counter: int) -> None:
        """Decoding kinds: see a frame in the window before the probability draw (the first one sets the state)."""

    def apply(self, spec: Any, state: Any, item: Output, rng: random.Random, values: dict[str, float],
              counter: int, contract: Contract) -> list[Output]:
        """The frames to send instead of ``item`` when the fault hits it."""
        raise NotImplementedError

    def flush(self, state: Any) -> list[Output]:
        """Frames still held when the stage stops, so none is lost."""
        return []


class NodeKind(FaultKind):
    """A fault that is a third node on the bus, sending frames of its own at ``rate``."""

    target: ClassVar[str] = "none"

    def frame(self, spec: Any, rng: random.Random, counter: int, contract: Contract) -> tuple[int, bytes, int]:
        """The next frame: ``(frame_id, data, next_counter)``."""
        raise NotImplementedError


_KINDS: dict[str, FaultKind] = {}


def register(cls: type[FaultKind]) -> type[FaultKind]:
    """Class decorator: make the kind known by its ``name`` (a second kind of that name is a bug)."""
    if cls.name in _KINDS:
        raise ValueError(f"fault kind {cls.name!r} registered twice")
    _KINDS[cls.name] = cls()
    return cls


def get(name: str) -> FaultKind:
    """The kind called ``name``."""
    try:
        return _KINDS[name]
    except KeyError:
        raise UnknownKindError(f"unknown fault kind {name!r}; valid kinds: {', '.join(_KINDS)}") from None


def names() -> tuple[str, ...]:
    """Every registered kind, proxy kinds first, in registration order."""
    return tuple(sorted(_KINDS, key=lambda n: isinstance(_KINDS[n], NodeKind)))
