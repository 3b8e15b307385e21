"""The real-time pacer's schedule on a simulated clock: absolute deadlines, the spin tail, missed cycles."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from common.duration_histogram import DurationHistogram
from plant import pacer as pacer_module
from plant.pacer import Pacer, lateness_summary, set_timer_slack


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> _Clock:
    c = _Clock()
    monkeypatch.setattr(pacer_module.time, "perf_counter", c)
    return c


def test_sleeps_until_the_spin_tail_then_polls_without_timeout_up_to_the_deadline(clock: _Clock) -> None:
    p = Pacer(0.01, spin_s=0.001)
    p.start()
    timeouts = []

    def poll(timeout: float) -> bool:
        timeouts.append(round(timeout, 9))
        clock.t += timeout if timeout > 0 else 0.0004  # a sleep lasts its timeout; a poll costs 0.4 ms
        return False

    p.wait(poll)
    assert timeouts == [0.009, 0.0, 0.0, 0.0]  # sleep to 9 ms, then polls at 9.0, 9.4, 9.8 ms
    assert p.last_late_s == pytest.approx(0.0002) and p.lateness.count == 1  # the last poll ended at 10.2 ms


def test_deadlines_are_absolute_a_late_cycle_does_not_shift_the_next(clock: _Clock) -> None:
    p = Pacer(0.01, spin_s=0.0)
    p.start()
    t0 = clock.t

    def late_poll(timeout: float) -> bool:
        clock.t += timeout + 0.004  # wakes 4 ms late
        return False

    p.wait(late_poll)
    assert clock.t == pytest.approx(t0 + 0.014)
    clock.t += 0.002  # the cycle's work

    def exact(timeout: float) -> bool:
        clock.t += timeout
        return False

    late_first = p.last_late_s
    p.wait(exact)
    assert clock.t == pytest.approx(t0 + 0.020)  # the second deadline is still t0 + 2 periods
    assert p.missed == 0 and late_first == pytest.approx(0.004) and p.last_late_s == pytest.approx(0.0)
    assert p.lateness.percentile_us(100) == 4000.0 and p.lateness.percentile_us(50) == 0.0


def test_a_cycle_late_by_more_than_a_period_counts_missed_cycles_and_restarts_the_schedule(clock: _Clock) -> None:
    p = Pacer(0.01, spin_s=0.0)
    p.start()
    t0 = clock.t

    def stalled(timeout: float) -> bool:
        clock.t += timeout + 0.025  # 2.5 periods late
        return False

    p.wait(stalled)
    assert p.missed == 2
    assert p.deadline == pytest.approx(t0 + 0.035)  # from now, not from the old schedule


def test_early_returns_of_poll_keep_waiting_until_the_deadline(clock: _Clock) -> None:
    p = Pacer(0.01, spin_s=0.0)
    p.start()
    calls = []

    def busy(timeout: float) -> bool:  # a frame arrives every 3 ms
        calls.append(timeout)
        clock.t += min(timeout, 0.003)
        return True

    p.wait(busy)
    assert len(calls) == 4 and p.last_late_s == pytest.approx(0.0)


def test_lateness_summary_and_timer_slack() -> None:
    h = DurationHistogram()
    for i in range(1, 1001):
        h.add(i * 1e-6 + 1e-9)  # 1 .. 1000 us
    s = lateness_summary(h)
    assert s["wake_late_p50_us"] == 500.0 and s["wake_late_max_us"] == pytest.approx(1000.0)
    assert s["wake_late_p99_us"] == 990.0 and s["wake_late_p999_us"] == 999.0
    assert lateness_summary(DurationHistogram()) == {}
    assert set_timer_slack(1000) is True  # Linux, no rights needed


def test_histogram_matches_numpy_to_the_microsecond_and_keeps_the_overflow_exact() -> None:
    rng = np.random.default_rng(3)
    x = rng.exponential(200e-6, size=20000)
    h = DurationHistogram()
    for v in x:
        h.add(float(v))
    xs = np.sort(x) * 1e6
    for q in ("50", "90", "99", "99.9"):  # the sample at rank ceil(q % of n), in exact arithmetic
        ref = xs[math.ceil(Fraction(q) * len(xs) / 100) - 1]
        assert ref - 1.0 <= h.percentile_us(float(q)) <= ref, q
    h.add(0.25)  # beyond the 100 ms of bins: the maximum is exact
    assert h.percentile_us(100) == pytest.approx(250000.0) and h.max_s == 0.25 and len(h) == 20001
    h.add(-1e-6)
    assert h.percentile_us(0) == 0.0
    assert DurationHistogram().percentile_us(50) != DurationHistogram().percentile_us(50)  # NaN when empty


def test_time_left_is_what_idle_work_may_use_before_the_next_wait_spins(clock: _Clock) -> None:
    p = Pacer(0.002, spin_s=0.0003)
    p.start()
    clock.t += 0.0005  # the cycle's step and frames
    assert p.time_left_s() == pytest.approx(0.0012)  # 2 ms - 0.5 ms of work - 0.3 ms of spin
    clock.t += 0.002
    assert p.time_left_s() < 0  # already late: no idle work fits


def test_the_stepped_pacer_has_no_deadline_to_keep() -> None:
    from plant.pacer import SteppedPacer

    assert SteppedPacer().time_left_s() == math.inf
