"""A process's result for its parent: one JSON object in a file the parent names (``--summary-json``).

Why a file and not a line on stderr: a parent that scrapes text breaks when a library prints a
warning or a line wraps, and it cannot tell a count from a measurement once both are floats. The
summary is written atomically at the very end (also after SIGINT/SIGTERM), integers as integers,
so a reader sees either nothing or the whole object.
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from common.atomic_io import atomic_path

SUMMARY_FLAG = "--summary-json"


def add_summary_argument(parser: argparse.ArgumentParser) -> None:
    """``--summary-json PATH``: where the command writes its end-of-run summary."""
    parser.add_argument(SUMMARY_FLAG, dest="summary_json", metavar="PATH", default=None,
                        help="at the end, write the run's summary to PATH as one JSON object (counts as integers)")


def write_summary(path: str | os.PathLike[str] | None, summary: Mapping[str, Any]) -> None:
    """Write ``summary`` to ``path`` atomically (nothing when ``path`` is None)."""
    if path is None:
        return
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(dict(summary), sort_keys=False) + "\n")


def read_summary(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The summary a child wrote, or None if it wrote none (it died before its end)."""
    p = Path(path)
    if not p.is_file():
        return None
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return data if isinstance(data, dict) else None


def summary_line(name: str, summary: Mapping[str, Any], float_digits: int | None = 1) -> str:
    """``name {...}``: the summary as one line for people, floats rounded, integers as they are."""
    def show(v: Any) -> Any:
        return round(v, float_digits) if isinstance(v, float) and float_digits is not None else v

    return f"{name} " + json.dumps({k: show(v) for k, v in summary.items()})
