"""Wall-clock marks of one step's way through the bench, one row per step, for a per-hop breakdown.

Why: a lock-step step passes five places (the plant's step and send, the hub's relay, the ECU's
cycle, the hub's relay back, the plant's receive), each in its own process. A latency histogram in
one of them says how long the whole way took, not where the time went. The plant and the ECU each
keep a :class:`HopTrace` (``--trace FILE``); the hub stamps every frame it relays with its own wall
clock (rig/bench/relay.py), and the frames carry that stamp to the next node, so the two nodes' rows
joined on the step say how long each hop took (``benchmarks/step_breakdown.py``). Every mark is
``time.time()``, the clock the hub stamps with, the same in every process of the machine.

The arrays are allocated up front and doubled when full, so marking a step costs a few stores, and
nothing at all when no trace was asked for (the nodes hold ``None`` then).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path

INITIAL_ROWS = 65536


class HopTrace:
    """Rows of (step, mark_1 .. mark_n) [s, wall clock]; a mark not taken in a row stays NaN."""

    def __init__(self, marks: Sequence[str], rows: int = INITIAL_ROWS) -> None:
        if not marks or len(set(marks)) != len(marks):
            raise ValueError(f"give distinct mark names, got {list(marks)}")
        self.marks = tuple(marks)
        self._index = {name: i + 1 for i, name in enumerate(self.marks)}
        self._data = np.full((max(1, rows), len(self.marks) + 1), np.nan)
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def column(self, name: str) -> int:
        """The column a mark is stored in (look it up once, then :meth:`mark` by number in the hot path)."""
        return self._index[name]

    def begin(self, step: int) -> None:
        """Start the row of ``step``; the marks that follow go into it."""
        if self._n == self._data.shape[0]:
            grown = np.full((2 * self._n, self._data.shape[1]), np.nan)
            grown[: self._n] = self._data
            self._data = grown
        self._data[self._n, 0] = step
        self._n += 1

    def mark(self, column: int, t_s: float) -> None:
        """Put the time ``t_s`` into the current row's ``column`` (from :meth:`column`); before any row, ignored."""
        if self._n:
            self._data[self._n - 1, column] = t_s

    def rows(self) -> np.ndarray:
        """The rows so far (n, 1 + marks): step, then each mark [s]."""
        return self._data[: self._n].copy()

    def write_csv(self, path: str | Path) -> Path:
        """The rows as CSV (a header ``step,<marks>``; times to the microsecond), written atomically."""
        buf = io.StringIO()
        buf.write(",".join(("step", *self.marks)) + "\n")
        for row in self._data[: self._n]:
            buf.write(f"{int(row[0])}," + ",".join("" if np.isnan(v) else f"{v:.6f}" for v in row[1:]) + "\n")
        dest = Path(path)
        with atomic_path(dest) as tmp:
            tmp.write_text(buf.getvalue())
        return dest


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """A trace file back as columns: ``step`` (int) and each mark [s] (NaN where not taken)."""
    text = Path(path).read_text().splitlines()
    if not text or not text[0].startswith("step"):
        raise ValueError(f"{path}: not a hop trace (its first line must be 'step,<marks>')")
    names = text[0].split(",")
    values = np.array([[float(v) if v else np.nan for v in line.split(",")] for line in text[1:] if line],
                      dtype=np.float64).reshape(-1, len(names))
    out = {n: values[:, i] for i, n in enumerate(names)}
    out["step"] = out["step"].astype(np.int64)
    return out
