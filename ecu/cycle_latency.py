"""The ECU's own frame-to-command latency, measured in the running node without allocating.

What a plant waits for is the time from the frame that completes a cycle (the step sync, on the
bench the last input frame of the period) arriving in the ECU to the damper command being encoded
and handed to the bus. The node measures it every cycle and keeps it in a fixed histogram of 1 us
bins (one list preallocated at start-up, one integer increment a cycle): a long soak costs no
memory and no garbage, and the summary still gives p50, p99 and the maximum to the microsecond.
"""

from __future__ import annotations

from dataclasses import dataclass, field

HISTOGRAM_SPAN_US = 20_000
"""Latencies up to this many microseconds are binned; longer ones only count (and set the max)."""


@dataclass
class LatencyHistogram:
    """Counts of latencies in 1 us bins, ``[0, HISTOGRAM_SPAN_US)``, plus the longer ones and the max."""

    counts: list[int] = field(default_factory=lambda: [0] * HISTOGRAM_SPAN_US)
    beyond: int = 0
    """Latencies of ``HISTOGRAM_SPAN_US`` or more (their values are lost, except the longest)."""
    max_ns: int = 0

    def add(self, latency_ns: int) -> None:
        """One cycle's latency [ns]."""
        us = latency_ns // 1000
        if us < HISTOGRAM_SPAN_US:
            self.counts[us] += 1
        else:
            self.beyond += 1
        if latency_ns > self.max_ns:
            self.max_ns = latency_ns

    @property
    def total(self) -> int:
        return sum(self.counts) + self.beyond

    def percentile_us(self, q: float) -> float | None:
        """The ``q``-th percentile [us], as the upper edge of its bin (None before the first cycle).

        A percentile that falls among the latencies beyond the span is reported as the maximum.
        """
        n = self.total
        if n == 0:
            return None
        rank = q / 100.0 * n
        seen = 0
        for us, c in enumerate(self.counts):
            seen += c
            if c and seen >= rank:
                return float(us + 1)
        return self.max_ns / 1000.0

    def summary(self, prefix: str) -> dict[str, float | int]:
        """``{prefix}_p50_us``, ``_p99_us``, ``_p999_us``, ``_max_us`` and ``_cycles`` (empty before any cycle)."""
        n = self.total
        if n == 0:
            return {}
        return {f"{prefix}_p50_us": self.percentile_us(50), f"{prefix}_p99_us": self.percentile_us(99),
                f"{prefix}_p999_us": self.percentile_us(99.9), f"{prefix}_max_us": round(self.max_ns / 1000.0, 1),
                f"{prefix}_cycles": n}
