"""Warming the ECU's hot path just before a periodic cycle is due.

Why: on the bench's shared cores a process that slept for most of a 10 ms period wakes up with cold
caches, and its first cycle runs at a fraction of its speed: the network that takes 12 us in a tight
loop takes about 300 us after a 9 ms sleep (docs/can-bus.md). In real time at 100 Hz the ECU's own
time from the last input frame to the encoded command was p50 605-703 us against 281 us in lock-step,
where it hardly sleeps. So when the cycles come periodically, the node can wake ``lead_s`` before the next
one is due and run the pure parts of its cycle once on the last inputs, results thrown away: the
decoders on the last frames, the network on its present window, the law on the last inputs, the
encoders on the last outputs. Nothing of it changes a state (tests/test_cycle_warmup.py runs a loop with
and without warming and compares every command bit for bit), so it cannot change what the ECU sends,
only how soon.

In lock-step the cycles follow each other as fast as the plant steps (about 1 ms apart at 8x real
time); nothing sleeps long enough to go cold, and no warming is scheduled.

It is off by default. On this 2-core machine a warm-up 1 ms before the ECU's cycle lands about when
the plant wakes for its deadline: in five 30 s runs at 100 Hz the ECU's latency p50 went from
619-720 to 398-569 us, but the plant's wake-up lateness p99 from 170-402 to 213-1103 us, and a
30-minute soak with it missed 35 of 180000 cycles. With a 3 ms lead the plant kept its timing
(112-559 us) and the ECU gained little (544-635 us). Where the ECU has a core of its own, the
trade is different; ``ecu run --warm-lead-ms 1`` turns it on.
"""

from __future__ import annotations

WARM_LEAD_S = 0.0
"""How long before the next cycle is due the node warms its path (``ecu run --warm-lead-ms``; 0: never)."""
MEASURED_LEAD_S = 1.0e-3
"""The lead the figures above were measured with."""
PERIODIC_FRACTION = 0.5
"""Cycles at least this fraction of the nominal period apart count as periodic (real time)."""


def next_warm_at(last_cycle_s: float, interval_s: float | None, period_s: float, lead_s: float) -> float | None:
    """When to warm before the next cycle [s, the clock of ``last_cycle_s``], or None for no warming.

    ``interval_s`` is the time between the last two cycles: warming is scheduled only when it is at least
    :data:`PERIODIC_FRACTION` of the nominal ``period_s`` (real time, not lock-step) and the lead leaves
    time before the cycle (``0 < lead_s < period_s``).
    """
    if interval_s is None or lead_s <= 0.0 or lead_s >= period_s or interval_s < PERIODIC_FRACTION * period_s:
        return None
    return last_cycle_s + period_s - lead_s
