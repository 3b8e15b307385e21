"""Wall-clock pacing for the real-time plant: absolute deadlines, a short spin before each, lateness kept.

Why not just ``recv(timeout=remaining)`` until the deadline, as before: the kernel wakes a sleeping
thread some time after its timer expires (timer slack, 50 us by default, plus the scheduler's wake-up
latency, which on a loaded 2-core machine reaches milliseconds). Here the loop sleeps in ``recv`` (so
commands still arrive) until :attr:`Pacer.spin_s` before the deadline, then polls without sleeping
until the deadline itself. The timer slack of the thread is set to 1 us (``prctl(PR_SET_TIMERSLACK)``,
no rights needed on Linux). Deadlines are absolute (``t0 + k * period``): a late cycle does not shift
the later ones, unless it was late by more than a whole period (then that many cycles are counted as
missed and the schedule restarts from now, as before).

Lateness (when the cycle's work starts, minus its deadline) goes into a fixed-size histogram
(:class:`common.duration_histogram.DurationHistogram`), for the node's summary: p50, p99, p99.9 and
max in microseconds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import sys
import time
from collections.abc import Callable

from common.duration_histogram import DurationHistogram

__all__ = ["DEFAULT_SPIN_S", "Pacer", "lateness_summary", "set_timer_slack"]

DEFAULT_SPIN_S = 0.0003
"""Busy-poll this long before each deadline [s]: 3 % of a 10 ms cycle's CPU, against wake-ups up to
milliseconds late when the machine is busy."""
_PR_SET_TIMERSLACK = 29


def set_timer_slack(ns: int = 1000) -> bool:
    """Ask Linux to wake this thread's timers within ``ns`` of their expiry; False where not possible."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class Pacer:
    """The deadlines of one real-time loop of ``period_s``, and how late each cycle started."""

    def __init__(self, period_s: float, spin_s: float = DEFAULT_SPIN_S,
                 lateness: DurationHistogram | None = None) -> None:
        self.period_s = float(period_s)
        self.spin_s = min(float(spin_s), self.period_s / 4)
        self.deadline = time.perf_counter()
        self.lateness = DurationHistogram() if lateness is None else lateness
        """Per cycle, when its wait ended minus its deadline [s] (the caller's histogram, if it passed one)."""
        self.last_late_s = 0.0
        self.missed = 0
        set_timer_slack()

    def start(self) -> None:
        """The first cycle starts now."""
        self.deadline = time.perf_counter()

    def time_left_s(self) -> float:
        """Time until the next wait starts spinning [s] (negative when late): what idle work may use."""
        return self.deadline + self.period_s - self.spin_s - time.perf_counter()

    def wait(self, poll: Callable[[float], bool]) -> None:
        """Until the next deadline, calling ``poll(timeout_s)`` (it may return early: ``True`` = it got
        something); sleeps in ``poll`` until the spin tail, then polls with timeout 0 up to the deadline.
        """
        self.deadline += self.period_s
        deadline, spin_from = self.deadline, self.deadline - self.spin_s
        while True:
            now = time.perf_counter()
            if now >= deadline:
                break
            if now < spin_from:
                poll(spin_from - now)
            else:
                poll(0.0)
        late = time.perf_counter() - deadline
        if late > self.period_s:  # a whole cycle or more lost: count them, restart the schedule from now
            self.missed += int(late // self.period_s)
            self.deadline = time.perf_counter()
        self.lateness.add(late)
        self.last_late_s = late



def lateness_summary(lateness: DurationHistogram) -> dict[str, float]:
    """Lateness p50, p99, p99.9 and max [us] (empty for no cycles): what the node's summary reports."""
    if not lateness.count:
        return {}
    return {"wake_late_p50_us": lateness.percentile_us(50), "wake_late_p99_us": lateness.percentile_us(99),
            "wake_late_p999_us": lateness.percentile_us(99.9), "wake_late_max_us": lateness.max_s * 1e6}


class SteppedPacer:
    """Pacing in simulated time, for a plant whose bus answers before ``send`` returns (one process).

    Each cycle ``wait`` takes what the bus holds (``poll(0)`` until it says nothing came) and returns:
    the plant then runs its real-time rules (the last command holds, three cycles without one put the
    dampers on the fail-safe current) on a clock no scheduler can disturb, so a run is repeatable to
    the last bit. Nothing is ever late, so nothing is missed.
    """

    def __init__(self, lateness: DurationHistogram | None = None) -> None:
        self.lateness = DurationHistogram() if lateness is None else lateness
        self.missed = 0
        self.last_late_s = 0.0

    def start(self) -> None:
        """Nothing to wait for: simulated time starts with the first step."""

    def time_left_s(self) -> float:
        """No wall-clock deadline: idle work always has time."""
        return math.inf

    def wait(self, poll: Callable[[float], bool]) -> None:
        """Take every frame already there; return when the bus has none left."""
        while poll(0.0):
            pass
