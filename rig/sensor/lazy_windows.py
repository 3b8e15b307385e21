"""Training windows gathered per batch from the time-ordered columns, instead of held as one matrix.

Why: a window of W samples of F inputs repeats every sample W times. Held as a matrix, the 2986
corpus scenarios' 10-sample windows took most of the 14.4 GB a training needed, which is what kept
the corpus from growing. Gathered per batch of 1024 rows, the windows cost a few MB at a time; the
columns they come from are W times smaller than the matrix.

Rows are the same numbers as :func:`rig.sensor.models.windowed` (oldest sample first), tested.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def window_ends(scenario: np.ndarray, window: int, stride: int = 1) -> np.ndarray:
    """Index of each window's last sample: every ``stride``-th full window of each scenario, in time order.

    A scenario's rows must be contiguous (as the corpus and dataset loaders concatenate them).
    """
    if stride < 1:
        raise ValueError(f"stride must be >= 1, got {stride}")
    ids = np.asarray(scenario)
    starts = np.flatnonzero(np.r_[True, ids[1:] != ids[:-1]])
    stops = np.r_[starts[1:], ids.size]
    parts = [np.arange(a + window - 1, b, stride) for a, b in zip(starts, stops, strict=True) if b - a >= window]
    return np.concatenate(parts).astype(np.int64) if parts else np.empty(0, dtype=np.int64)


@dataclass(frozen=True)
class LazyWindows:
    """The windows ending at ``ends`` over ``columns`` (n, F) float32, flattened oldest first."""

    columns: np.ndarray
    ends: np.ndarray
    window: int

    def __len__(self) -> int:
        return int(self.ends.size)

    @property
    def shape(self) -> tuple[int, int]:
        return len(self), self.window * self.columns.shape[1]

    def take(self, rows: np.ndarray) -> np.ndarray:
        """The windows of ``rows`` (indices into ``ends``) as a (len(rows), W * F) float32 array."""
        lag = np.arange(1 - self.window, 1)
        return self.columns[self.ends[np.asarray(rows)][:, None] + lag].reshape(len(rows), -1)

    def subset(self, mask: np.ndarray) -> LazyWindows:
        """The windows where ``mask`` (over ``ends``) is true: the same columns, no copy of them."""
        return LazyWindows(self.columns, self.ends[mask], self.window)

    def last(self, columns: list[int]) -> np.ndarray:
        """The newest sample's values of these input columns, one row per window."""
        return self.columns[self.ends][:, columns]

    def materialise(self, chunk: int = 65536) -> np.ndarray:
        """All windows as one matrix (for a validation set, a tenth of the rows)."""
        out = np.empty(self.shape, dtype=self.columns.dtype)
        for a in range(0, len(self), chunk):
            out[a:a + chunk] = self.take(np.arange(a, min(a + chunk, len(self))))
        return out

    def zscore_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """Per flattened feature (lag by lag), the mean and standard deviation over the windows, in float64;
        a constant feature gets std 1, as :func:`rig.sensor.train.zscore_stats`."""
        means, stds = [], []
        for lag in range(self.window - 1, -1, -1):  # oldest first
            x = self.columns[self.ends - lag].astype(np.float64)
            means.append(x.mean(axis=0))
            stds.append(x.std(axis=0))
        mean, std = np.concatenate(means), np.concatenate(stds)
        return mean, np.where(std > 1e-12, std, 1.0)
