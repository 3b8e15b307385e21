"""Fault injection, the frame part: how one frame becomes zero or more frames under the faults of one direction.

Pure like :mod:`rig.injection.spec` (the spec side): the proxy and the flood node own sockets, threads and
clocks; here every decision takes the frame, the wall time and the simulated time as arguments and
draws from a seeded :class:`random.Random`, so a test can prove each transform exactly.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import Any

from dbc.codec import Validity, decode
from dbc.contract import Contract, default_contract
from rig.injection import registry
from rig.injection.registry import Output, ProxyKind
from rig.injection.spec import FaultSpec, FaultSpecError, check_fault

__all__ = ["FaultStage", "FaultWindow", "Output", "fault_report", "fault_rng"]


@dataclass
class FaultWindow:
    """When one fault was on, in wall and simulated time, for the events file.

    Each entry of :attr:`windows` has ``on_wall_time``, ``on_sim_time``, ``off_wall_time`` and
    ``off_sim_time``; the off times stay None while the fault is still on.
    """

    spec: FaultSpec
    active: bool = False
    windows: list[dict[str, float | None]] = field(default_factory=list)

    def update(self, sim_t: float, wall_t: float) -> bool:
        """Move to simulated time ``sim_t``; True if the fault just switched on (its state restarts)."""
        now = self.spec.active(sim_t)
        if now and not self.active:
            self.windows.append({"on_wall_time": wall_t, "on_sim_time": sim_t,
                                 "off_wall_time": None, "off_sim_time": None})
        elif self.active and not now:
            self.windows[-1].update(off_wall_time=wall_t, off_sim_time=sim_t)
        switched_on = now and not self.active
        self.active = now
        return switched_on


def fault_rng(spec: FaultSpec) -> random.Random:
    """The fault's own generator: its seed plus what it is, so two faults left at seed 0 draw differently."""
    return random.Random(f"{spec.seed}/{spec.kind}/{spec.target}")


def fault_report(spec: FaultSpec, window: FaultWindow, counters: dict[str, int]) -> dict[str, object]:
    """One fault's entry of the events file."""
    return {"text": spec.to_text(), "spec": spec.as_dict(), "windows": [dict(w) for w in window.windows],
            "counters": dict(counters)}


@dataclass
class _Fault:
    """One proxy fault: its kind, and the little state the kind keeps while it runs."""

    spec: FaultSpec
    kind: ProxyKind
    frame_id: int | None  # None: every frame
    window: FaultWindow
    rng: random.Random
    counters: dict[str, int]
    state: Any = None


class FaultStage:
    """Applies proxy faults, chained in the given order, to the frames of one direction.

    ``process(frame_id, data, t)`` returns what to send instead of the frame: nothing (dropped,
    held back), the frame unchanged or altered, later (``due_time > t``) or twice. Simulated time,
    which opens and closes the fault windows, is set with :meth:`set_time`. Not thread-safe: the
    proxy serialises its calls.
    """

    def __init__(self, faults: tuple[FaultSpec, ...] | list[FaultSpec], contract: Contract | None = None, *,
                 sim_t: float = 0.0, wall_t: float = 0.0) -> None:
        self.contract = contract or default_contract()
        self._faults: list[_Fault] = []
        for spec in faults:
            kind = registry.get(spec.kind)
            if not isinstance(kind, ProxyKind):
                raise FaultSpecError(f"fault '{spec.to_text()}': {spec.kind} is sent by a flood node, "
                                     "not applied to passing frames")
            check_fault(spec, self.contract)
            frame_id = None if spec.message is None else self.contract.by_name(spec.message).frame_id
            counters = {"seen": 0, "in_window": 0, kind.verb: 0}
            self._faults.append(_Fault(spec, kind, frame_id, FaultWindow(spec), fault_rng(spec), counters,
                                       kind.new_state(spec)))
        self.frames_in = 0
        self.frames_out = 0
        self.sim_time = sim_t
        self.set_time(sim_t, wall_t)

    @property
    def faults(self) -> tuple[FaultSpec, ...]:
        return tuple(f.spec for f in self._faults)

    def set_time(self, sim_t: float, wall_t: float) -> None:
        """Advance simulated time; a fault that switches on starts afresh (its kind says what that resets)."""
        self.sim_time = sim_t
        for f in self._faults:
            if f.window.update(sim_t, wall_t):
                f.state = f.kind.window_opened(f.spec, f.state)

    def process(self, frame_id: int, data: bytes | bytearray, t: float) -> list[Output]:
        """The frames to send for one received frame (received at time ``t``)."""
        self.frames_in += 1
        items = [Output(t, frame_id, bytes(data))]
        for f in self._faults:
            items = [out for item in items for out in self._apply(f, item)]
        self.frames_out += len(items)
        return items

    def flush(self) -> list[Output]:
        """Frames still held back (reorder), to send when the stage stops, so none is lost."""
        out = [held for f in self._faults for held in f.kind.flush(f.state)]
        self.frames_out += len(out)
        return sorted(out, key=lambda o: o.due_time)

    @property
    def counters(self) -> dict[str, int]:
        """Frames in and out, and the sum over faults of what each kind did."""
        out = {"frames_in": self.frames_in, "frames_out": self.frames_out}
        for f in self._faults:
            verb = f.kind.verb
            out[verb] = out.get(verb, 0) + f.counters[verb]
        return out

    def report(self) -> list[dict[str, object]]:
        """Per fault: spec, on/off windows and counters (the events file's entries)."""
        return [fault_report(f.spec, f.window, f.counters) for f in self._faults]

    def _apply(self, f: _Fault, item: Output) -> list[Output]:
        spec, kind = f.spec, f.kind
        if f.frame_id is not None and item.frame_id != f.frame_id:
            return [item]
        f.counters["seen"] += 1
        released = kind.release(f.state, item)
        if released is not None:
            return released
        if not f.window.active or not kind.applies_to(item):
            return [item]
        f.counters["in_window"] += 1
        values: dict[str, float] = {}
        counter = 0
        if kind.decodes:
            d = decode(item.frame_id, item.data, last_counter=None, contract=self.contract)
            if d.counter is None or Validity.BAD_CRC in d.validity:
                return [item]  # not a contract frame, or corrupt already: a sender's fault cannot repair it
            values, counter = dict(d.values), d.counter
            kind.observe(spec, f.state, item, values, counter)
        if f.rng.random() >= spec.probability:
            return [item]
        f.counters[kind.verb] += 1
        return kind.apply(spec, f.state, item, f.rng, values, counter, self.contract)
