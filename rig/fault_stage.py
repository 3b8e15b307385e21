"""Fault injection, the frame part: how one frame becomes zero or more frames under the faults of one direction.

Pure like :mod:`rig.faults` (the spec side): the proxy and the flood node own sockets, threads and
clocks; here every decision takes the frame, the wall time and the simulated time as arguments and
draws from a seeded :class:`random.Random`, so a test can prove each transform exactly.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from typing import NamedTuple

from dbc.codec import Validity, decode, encode
from dbc.contract import Contract, default_contract
from rig.faults import PROXY_KINDS, VERBS, FaultSpec, FaultSpecError, check_fault

__all__ = ["FaultStage", "FaultWindow", "Output", "fault_report", "fault_rng"]


class Output(NamedTuple):
    """One frame a stage emits: send it at ``due_time`` (on the clock of the ``t`` given to the stage)."""

    due_time: float
    frame_id: int
    data: bytes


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
    """One proxy fault and the little state it needs while it runs."""

    spec: FaultSpec
    frame_id: int | None  # None: every frame
    window: FaultWindow
    rng: random.Random
    counters: dict[str, int]
    frozen: dict[int, int] = field(default_factory=dict)  # freeze-counter: the counter held, per frame ID
    stuck_value: float | None = None
    held: dict[int, Output] = field(default_factory=dict)  # reorder: one frame held back, per frame ID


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
            if spec.kind not in PROXY_KINDS:
                raise FaultSpecError(f"fault '{spec.to_text()}': {spec.kind} is sent by a flood node, "
                                     "not applied to passing frames")
            check_fault(spec, self.contract)
            frame_id = None if spec.message is None else self.contract.by_name(spec.message).frame_id
            counters = {"seen": 0, "in_window": 0, VERBS[spec.kind]: 0}
            self._faults.append(_Fault(spec, frame_id, FaultWindow(spec), fault_rng(spec), counters))
        self.frames_in = 0
        self.frames_out = 0
        self.sim_time = sim_t
        self.set_time(sim_t, wall_t)

    @property
    def faults(self) -> tuple[FaultSpec, ...]:
        return tuple(f.spec for f in self._faults)

    def set_time(self, sim_t: float, wall_t: float) -> None:
        """Advance simulated time; a fault that switches on starts afresh (new frozen counter, stuck value)."""
        self.sim_time = sim_t
        for f in self._faults:
            if f.window.update(sim_t, wall_t):
                f.frozen.clear()
                f.stuck_value = f.spec.value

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
        out = [held for f in self._faults for held in f.held.values()]
        for f in self._faults:
            f.held.clear()
        self.frames_out += len(out)
        return sorted(out, key=lambda o: o.due_time)

    @property
    def counters(self) -> dict[str, int]:
        """Frames in and out, and the sum over faults of what each kind did."""
        out = {"frames_in": self.frames_in, "frames_out": self.frames_out}
        for f in self._faults:
            verb = VERBS[f.spec.kind]
            out[verb] = out.get(verb, 0) + f.counters[verb]
        return out

    def report(self) -> list[dict[str, object]]:
        """Per fault: spec, on/off windows and counters (the events file's entries)."""
        return [fault_report(f.spec, f.window, f.counters) for f in self._faults]

    def _apply(self, f: _Fault, item: Output) -> list[Output]:
        spec = f.spec
        if f.frame_id is not None and item.frame_id != f.frame_id:
            return [item]
        f.counters["seen"] += 1
        held = f.held.pop(item.frame_id, None)
        if held is not None:  # reorder: the held frame goes right after the next one of its ID
            return [item, held._replace(due_time=max(item.due_time, held.due_time))]
        if not f.window.active or (spec.kind == "bitflip" and not item.data):
            return [item]
        f.counters["in_window"] += 1
        values: dict[str, float] = {}
        counter = 0
        if spec.kind in ("freeze-counter", "stuck-signal"):
            d = decode(item.frame_id, item.data, last_counter=None, contract=self.contract)
            if d.counter is None or Validity.BAD_CRC in d.validity:
                return [item]  # not a contract frame, or corrupt already: a sender's fault cannot repair it
            values, counter = dict(d.values), d.counter
            f.frozen.setdefault(item.frame_id, counter)  # the first frame in the window sets them
            if f.stuck_value is None and spec.signal is not None:
                f.stuck_value = values[spec.signal]
        if f.rng.random() >= spec.probability:
            return [item]
        f.counters[VERBS[spec.kind]] += 1
        kind = spec.kind
        if kind == "drop":
            return []
        if kind == "delay":
            return [item._replace(due_time=item.due_time + spec.delay_s)]
        if kind == "duplicate":
            return [item, item]
        if kind == "reorder":
            f.held[item.frame_id] = item
            return []
        if kind == "bitflip":
            bit = f.rng.randrange(8 * len(item.data))
            data = bytearray(item.data)
            data[bit // 8] ^= 1 << (bit % 8)
            return [item._replace(data=bytes(data))]
        msg = self.contract.by_frame_id(item.frame_id)
        if kind == "freeze-counter":  # a sender whose counter is stuck still computes a valid CRC
            return [item._replace(data=encode(msg, values, f.frozen[item.frame_id], strict=False))]
        values[spec.signal or ""] = float(f.stuck_value or 0.0)  # stuck-signal: original counter, valid CRC
        return [item._replace(data=encode(msg, values, counter, strict=False))]
