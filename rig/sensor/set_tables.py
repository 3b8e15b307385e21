"""One summary table from several ``sensor_metrics.csv`` files of ``rig evaluate-sensor --set``.

Why: a model card and the README compare models over sets and variants; each figure has to come
from a measured CSV, not be typed in. ``python -m rig.sensor.set_tables A.csv B.csv ...`` prints a
Markdown table, one row per (model, set, variant): RMSE mean, R^2 mean, median and worst over
corners and scenarios, the same over the corners that move (true RMS >= MOVING_RMS_MPS), and
the in-sample count.
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rig.sensor.set_eval import MOVING_RMS_MPS


def _rows(paths: Sequence[Path]) -> dict[tuple[str, str, str], list[dict[str, str]]]:
    groups: dict[tuple[str, str, str], list[dict[str, str]]] = {}
    seen: set[tuple[str, ...]] = set()
    for p in paths:
        with Path(p).open(newline="") as fh:
            for r in csv.DictReader(fh):
                key = (Path(r["model"]).stem if r["model"] != "kalman" else "kalman", r["set"], r["variant"])
                if (*key, r["scenario"], r["corner"]) in seen:  # the same row in two files counts once
                    continue
                seen.add((*key, r["scenario"], r["corner"]))
                groups.setdefault(key, []).append(r)
    return groups


def summary_table(paths: Sequence[Path]) -> str:
    """The Markdown table (see the module docstring); rows in the order the files give them."""
    lines = ["| model | set | variant | RMSE [m/s] | R^2 mean | R^2 median | R^2 worst | R^2 mean, moving corners "
             "| R^2 worst, moving | corners | in-sample |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (model, set_name, variant), rs in _rows(paths).items():
        r2 = np.array([float(r["r2"]) for r in rs])
        moving = np.array([not float(r.get("truth_rms") or "nan") < MOVING_RMS_MPS for r in rs])
        lines.append(f"| {model} | {set_name} | {variant} | {np.mean([float(r['rmse']) for r in rs]):.4f} | "
                     f"{np.mean(r2):.3f} | {np.median(r2):.3f} | {np.min(r2):.3f} | {np.mean(r2[moving]):.3f} | "
                     f"{np.min(r2[moving]):.3f} | {len(rs)} | {sum(r['in_sample'] == 'True' for r in rs)} |")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m rig.sensor.set_tables", description="One Markdown table, a row "
                                 "per (model, set, variant), from sensor_metrics.csv files of rig evaluate-sensor "
                                 "--set: RMSE, R^2 mean, median and worst, the same over the corners that move, "
                                 "and the in-sample count.")
    ap.add_argument("csv", nargs="+", metavar="CSV", help="sensor_metrics.csv files")
    paths = [Path(a) for a in ap.parse_args(argv).csv]
    missing = [p for p in paths if not p.is_file()]
    if missing:
        print(f"set_tables: error: {missing[0]}: not found; give sensor_metrics.csv files of rig evaluate-sensor "
              "--set", file=sys.stderr)
        return 2
    try:
        print(summary_table(paths))
    except BrokenPipeError:  # piped into head: the reader has what it wanted
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
