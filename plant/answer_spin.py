"""Lock-step: busy-poll for the ECU's answer a short while before sleeping, where that pays.

Why: on this kind of machine (a virtual machine with two cores) a process that sleeps in ``recv``
for the 0.6-1 ms a lock-step answer takes wakes up slowly, and runs slowly for a while after: its
CPU went idle and the hypervisor took it (measured: a 12 us call takes about 110 us as the first
thing after a 2 ms sleep). Polling the socket instead keeps the plant's core awake and warm: on a
quiet machine lock-step ran 9.7x real time with a 1.5 ms poll against 6.4-7.7x without. On a busy
machine the same poll takes a core from the hub and the ECU, and lock-step got slower (5.5-5.8x
against 7.2-8.1x with one CPU-bound process beside it).

So the plant measures which is faster, while it runs: steps are grouped in blocks; each block runs
with or without the poll, the mode whose recent blocks were faster, now and then one with the other
mode, so that a change of the machine's load is noticed (after 4 blocks, then 8, 16, ... up to 64
while the verdict stands; after 4 again once it changes). Nothing here changes what the plant
computes, only how it waits. Only for a plant in its own process: in a process shared with the
ECU, a polling thread would hold the GIL the ECU needs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import can

__all__ = ["DEFAULT_ANSWER_SPIN_S", "AnswerSpin", "AnswerSpinConfig", "receive_polling"]

DEFAULT_ANSWER_SPIN_S = 0.0015
"""Poll this long for the answer before sleeping in ``recv`` [s] (when polling is the faster mode)."""


@dataclass(frozen=True)
class AnswerSpinConfig:
    spin_s: float = DEFAULT_ANSWER_SPIN_S
    """The poll's length [s]; 0 turns it off (the plant always sleeps in ``recv``)."""
    block_steps: int = 100
    """Steps per block: each block is timed as a whole and runs in one mode."""
    explore_every: int = 4
    """After this many blocks, one runs in the mode that is not the faster one (to notice a change); each
    such block that confirms the faster mode doubles the interval, up to ``explore_max``, and one that
    changes it starts it again from here."""
    explore_max: int = 64
    smoothing: float = 0.3
    """Weight of a new block's time in each mode's running mean (exponential)."""


class AnswerSpin:
    """Chooses, block by block, whether the plant polls for the answer (``spin_s``) or sleeps at once."""

    def __init__(self, cfg: AnswerSpinConfig | None = None) -> None:
        self.cfg = cfg or AnswerSpinConfig()
        if (self.cfg.spin_s < 0 or self.cfg.block_steps < 1 or self.cfg.explore_every < 2
                or self.cfg.explore_max < self.cfg.explore_every):
            raise ValueError("spin_s must be >= 0, block_steps >= 1, explore_every >= 2 and explore_max >= it")
        self.mean_step_s: dict[bool, float | None] = {True: None, False: None}
        """Running mean of a step's wall time [s] in blocks with the poll (True) and without (False)."""
        self.polling = self.cfg.spin_s > 0  # the first block polls, the second does not: both get measured
        self.blocks = {True: 0, False: 0}
        self._block = 0
        self._interval = self.cfg.explore_every
        self._next_explore = 2 + self._interval  # blocks 0 and 1 measure both modes
        self._exploring = False
        self._best: bool | None = None
        self._steps = 0
        self._t0: float | None = None

    @property
    def spin_s(self) -> float:
        """How long to poll for this step's answer [s] (0: sleep in ``recv`` at once)."""
        return self.cfg.spin_s if self.polling else 0.0

    def step(self, now_s: float) -> None:
        """Call once per step, at its start, with a monotonic clock [s]."""
        if self.cfg.spin_s <= 0:
            return
        if self._t0 is None:
            self._t0 = now_s
            return
        self._steps += 1
        if self._steps < self.cfg.block_steps:
            return
        self._record(self.polling, (now_s - self._t0) / self._steps)
        self._t0, self._steps = now_s, 0
        self._block += 1
        self.polling = self._next_mode()

    def _record(self, polling: bool, step_s: float) -> None:
        old = self.mean_step_s[polling]
        a = self.cfg.smoothing
        self.mean_step_s[polling] = step_s if old is None else (1 - a) * old + a * step_s
        self.blocks[polling] += 1

    def _next_mode(self) -> bool:
        poll, sleep = self.mean_step_s[True], self.mean_step_s[False]
        if poll is None or sleep is None:  # the start: one block of each
            return poll is None
        best = poll <= sleep
        if self._exploring:  # the block just timed tried the other mode: did it change the verdict?
            changed = best != self._best
            self._interval = self.cfg.explore_every if changed else min(2 * self._interval, self.cfg.explore_max)
            self._next_explore = self._block + self._interval
        self._best = best
        self._exploring = self._block >= self._next_explore
        return (not best) if self._exploring else best

    def summary(self) -> dict[str, int | float]:
        """Blocks run in each mode (integers) and their mean step times [us] (for the plant's summary)."""
        if self.cfg.spin_s <= 0:
            return {}
        out: dict[str, int | float] = {"answer_poll_blocks": self.blocks[True],
                                       "answer_sleep_blocks": self.blocks[False]}
        for mode, key in ((True, "answer_poll_step_us"), (False, "answer_sleep_step_us")):
            if self.mean_step_s[mode] is not None:
                out[key] = round(self.mean_step_s[mode] * 1e6, 1)  # type: ignore[operator]
        return out


def receive_polling(bus: can.BusABC, timeout_s: float, poll_until_s: float) -> can.Message | None:
    """The next frame: polled for without sleeping until ``poll_until_s`` (perf_counter), then waited for."""
    while time.perf_counter() < poll_until_s:
        msg = bus.recv(timeout=0)
        if msg is not None:
            return msg
    return bus.recv(timeout=timeout_s)
