"""Percentiles of a duration measured every cycle, in fixed memory: a 1-microsecond histogram.

Why not a list: a node that records its latency and its wake-up lateness every cycle grew by 64 bytes
a cycle (two Python floats in two lists): 11 MB over a 30-minute soak at 100 Hz, beyond the soak's
10 MB budget, and without end on an endless ``rig up``. Here each duration lands in one of
100 000 one-microsecond bins (0.8 MB, allocated once); longer ones are counted in an overflow bin and
the exact maximum is kept, so p50/p99/p99.9 are exact to 1 us below 100 ms.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DurationHistogram"]

_BINS = 100_000  # 1 us each: 0 .. 100 ms, then the overflow bin


class DurationHistogram:
    """Durations [s] added one at a time; percentiles and the maximum in microseconds."""

    def __init__(self) -> None:
        self._counts = np.zeros(_BINS + 1, dtype=np.int64)
        self.count = 0
        self.max_s = 0.0

    def add(self, seconds: float) -> None:
        """One duration (negative ones count as 0)."""
        us = int(seconds * 1e6) if 0 < seconds < _BINS * 1e-6 else (0 if not seconds > 0 else _BINS)  # inf: overflow
        self._counts[us if us < _BINS else _BINS] += 1
        self.count += 1
        if seconds > self.max_s:
            self.max_s = seconds

    def percentile_us(self, q: float) -> float:
        """The ``q``-th percentile (0-100) [us], to the bin (1 us); the maximum for a value in the overflow bin."""
        if not self.count:
            return float("nan")
        rank = max(1, int(np.ceil(q * self.count / 100.0 - 1e-9)))  # the sample at or above q %
        b = int(np.searchsorted(np.cumsum(self._counts), rank))
        return self.max_s * 1e6 if b >= _BINS else float(b)

    def __len__(self) -> int:
        return self.count
