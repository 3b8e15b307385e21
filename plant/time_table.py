"""Time tables from CSV files: a ``time_s`` column and one value column (steering angle, target speed).

One reader for the plant's two kinds of table, so both refuse a bad file the same way: one line
naming the file and what is wrong with it.
"""

from __future__ import annotations

import csv
from pathlib import Path

from plant.errors import ScenarioError


def read_time_table(path: str | Path, column: str, what: str,
                    min_rows: int = 1) -> tuple[Path, tuple[float, ...], tuple[float, ...]]:
    """The file's path and its ``time_s`` and ``column`` values; ScenarioError naming the file otherwise."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read {what} ({exc.strerror})") from None
    if len(rows) < min_rows or not rows or not {"time_s", column} <= set(rows[0]):
        raise ScenarioError(f"{path}: {what} needs a header 'time_s,{column}' and at least two rows")
    try:
        return path, tuple(float(r["time_s"]) for r in rows), tuple(float(r[column]) for r in rows)
    except (TypeError, ValueError):
        raise ScenarioError(f"{path}: {what} has a value that is not a number") from None
