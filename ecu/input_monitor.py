"""Per-message validity on the receiving side: timeout, E2E checks with hysteresis, as production parsers do.

Every input message the ECU needs gets a :class:`MessageMonitor`. A frame is *accepted* (its values
used) when the codec finds it OK, or when its only fault is a small counter jump (at most
``max_counter_delta``: frames were lost in between, the data itself is fresh and intact; AUTOSAR E2E
calls this OK-SOME-LOST). A repeated counter (duplicate, frozen counter), a larger jump, a bad CRC,
a wrong length or a raw value out of range rejects the frame.

The message as a whole is valid when

- a frame was accepted at least once,
- it is not timed out: fewer than ``timeout_cycles`` ECU cycles in a row went by without an accepted
  frame (3 cycles = 30 ms at 100 Hz), and
- its bad-frame score is not latched: every rejected frame adds one, every accepted frame takes one
  away (never below 0); at ``bad_frame_limit`` the message is invalid and stays so until the score
  is back at 0. A single corrupted frame therefore costs one stale cycle, not a mode change, while a
  persistent fault (every frame bad, or bad ones outnumbering good ones) disables the message.

The cycle counting makes the timeout exact in lock-step and in real time alike: the ECU's cycle is
paced by the plant's step-sync frame.
"""

from __future__ import annotations

from dataclasses import dataclass

from dbc.codec import MAX_COUNTER_DELTA, Decoded, Validity, usable
from ecu.status_flags import NO_FAULT, Fault

_FAULT_OF = {Validity.BAD_CRC: Fault.CRC, Validity.COUNTER_REPEATED: Fault.COUNTER,
             Validity.COUNTER_SKIPPED: Fault.COUNTER, Validity.BAD_LENGTH: Fault.LENGTH,
             Validity.OUT_OF_RANGE: Fault.RANGE}


@dataclass(frozen=True)
class MonitorConfig:
    """Receiver-check thresholds (counts of frames and ECU cycles)."""

    timeout_cycles: int = 3
    """A message is timed out after this many cycles without an accepted frame."""
    bad_frame_limit: int = 3
    """Bad-frame score at which a message becomes invalid (it recovers at score 0)."""
    max_counter_delta: int = MAX_COUNTER_DELTA
    """Largest accepted counter advance: 2 = one frame lost in between is tolerated."""


def frame_faults(validity: Validity) -> Fault:
    """The ECU fault bits for a codec validity."""
    out = NO_FAULT
    for flag, fault in _FAULT_OF.items():
        if validity & flag:
            out |= fault
    return out


class MessageMonitor:
    """Validity of one received message, updated per frame (:meth:`frame`) and per cycle (:meth:`tick`)."""

    def __init__(self, name: str, counter_modulus: int, cfg: MonitorConfig) -> None:
        self.name = name
        self.modulus = counter_modulus
        self.cfg = cfg
        self.seen = False
        self.age_cycles = 0
        self.score = 0
        self.latched = False
        self.fresh = False
        self.accepted = 0
        self.rejected = 0

    def frame(self, decoded: Decoded, last_counter: int | None) -> bool:
        """Judge one frame of this message; True if its values may be used."""
        accept = usable(decoded, last_counter, self.cfg.max_counter_delta, self.modulus)
        if accept:
            self.accepted += 1
            self.score = max(0, self.score - 1)
            if self.score == 0:
                self.latched = False
            self.seen = True
            self.fresh = True
        else:
            self.rejected += 1
            self.score = min(self.cfg.bad_frame_limit, self.score + 1)
            if self.score >= self.cfg.bad_frame_limit:
                self.latched = True
        return accept

    def tick(self) -> None:
        """Account one ECU cycle: the message ages unless a frame was accepted since the last tick."""
        self.age_cycles = 0 if self.fresh else self.age_cycles + 1
        self.fresh = False

    @property
    def timed_out(self) -> bool:
        return self.seen and self.age_cycles >= self.cfg.timeout_cycles

    @property
    def valid(self) -> bool:
        return self.seen and not self.timed_out and not self.latched

    def faults(self) -> Fault:
        """What makes this message invalid now (empty when valid or never seen)."""
        out = NO_FAULT
        if self.timed_out:
            out |= Fault.INPUT_TIMEOUT
        if self.latched:
            out |= Fault.MESSAGE_INVALID
        return out


class InputMonitors:
    """The monitors of every input message, and the view of the signals the ECU core may use."""

    def __init__(self, messages: dict[str, tuple[tuple[str, ...], int]], cfg: MonitorConfig | None = None) -> None:
        """``messages``: name -> (its signal names, its counter modulus)."""
        self.cfg = cfg or MonitorConfig()
        self.signals_of = {name: sigs for name, (sigs, _) in messages.items()}
        self.monitors = {name: MessageMonitor(name, mod, self.cfg) for name, (_, mod) in messages.items()}

    def frame(self, decoded: Decoded, last_counter: int | None) -> bool:
        mon = self.monitors.get(decoded.name or "")
        return mon.frame(decoded, last_counter) if mon is not None else usable(decoded, last_counter)

    def tick(self) -> Fault:
        """End of a cycle's reception: age every message; the faults of the messages now invalid."""
        out = NO_FAULT
        for mon in self.monitors.values():
            mon.tick()
            if mon.latched or mon.timed_out:  # Flag arithmetic only when there is a fault
                out |= mon.faults()
        return out

    def usable(self, latest: dict[str, float | None]) -> dict[str, float | None]:
        """``latest`` with every signal of an invalid message replaced by None."""
        view = dict(latest)
        for name, mon in self.monitors.items():
            if not mon.valid:
                for sig in self.signals_of[name]:
                    view[sig] = None
        return view

    def invalid_messages(self) -> list[str]:
        return [name for name, mon in self.monitors.items() if not mon.valid]
