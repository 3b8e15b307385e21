"""``rig tune``: search the linear skyhook's alpha, d_min, d_max, per scenario and for all together.

Each (setting, scenario) run is one task on dask.distributed: a LocalCluster on
127.0.0.1 by default, or any scheduler (``--scheduler tcp://HOST:8786``). Every
finished run is appended to ``tune_runs.csv`` at once, so an interrupted search
resumes where it stopped. Two results, both reported: the best setting per
scenario (an upper bound: a car cannot know which road it is on) and the one
setting with the best mean RMS change over all scenarios (the product).
"""

from __future__ import annotations

import csv
import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH
from rig.dist.cluster import dask_client

FIELDS = ("alpha", "d_min", "d_max", "road", "speed_kmh", "az_rms", "rms_change_pct")
DEFAULT_GRID = {"alpha": (0.2, 0.4, 0.6, 0.8, 1.0), "d_min": (1000.0, 1500.0, 2000.0),
                "d_max": (3000.0, 4500.0, 6000.0)}


@dataclass(frozen=True)
class Setting:
    alpha: float
    d_min: float
    d_max: float

    def params(self) -> dict[str, float]:
        return {"alpha": self.alpha, "d_min": self.d_min, "d_max": self.d_max}


def grid(alpha: Iterable[float], d_min: Iterable[float], d_max: Iterable[float]) -> list[Setting]:
    return [Setting(a, lo, hi) for a, lo, hi in itertools.product(alpha, d_min, d_max) if lo <= hi]


def run_one(setting: Setting, road: str, speed: float, passive_rms: float) -> dict[str, float | str]:
    """One closed-loop run of the proposed system (runs on a dask worker)."""
    from rig.comfort.evaluate import score
    from rig.comfort.runs import System, simulate

    res = simulate(System("proposed", "skyhook-linear", params=setting.params()), road, speed)
    row = score(res, road, speed, "proposed", passive_rms)
    return {"alpha": setting.alpha, "d_min": setting.d_min, "d_max": setting.d_max, "road": road,
            "speed_kmh": speed, "az_rms": row.az_rms, "rms_change_pct": row.rms_change_pct}


def passive_rms(road: str, speed: float) -> float:
    from rig.comfort.evaluate import score
    from rig.comfort.runs import System, simulate

    return score(simulate(System("passive", plant_passive=True), road, speed), road, speed, "passive", None).az_rms


def _done(path: Path) -> list[dict[str, str]]:
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _key(alpha, d_min, d_max, road, speed) -> tuple:
    return (round(float(alpha), 6), round(float(d_min), 3), round(float(d_max), 3), road, round(float(speed), 3))


def tune(settings: Sequence[Setting], out_dir: Path, roads: Sequence[str] = THESIS_ROADS,
         speeds: Sequence[float] = THESIS_SPEEDS_KMH, scheduler: str | None = None, workers: int = 2,
         progress: Callable[[int, int], None] | None = None,
         pairs: Sequence[tuple[str, float]] | None = None) -> list[dict[str, str]]:
    """Run every missing (setting, scenario); return all rows of ``tune_runs.csv``.

    The scenarios are ``pairs`` of (road spec, speed) when given (a road set), else every road at
    every speed."""
    from dask.distributed import as_completed

    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "tune_runs.csv"
    done = {_key(r["alpha"], r["d_min"], r["d_max"], r["road"], r["speed_kmh"]) for r in _done(path)}
    scenarios = list(pairs) if pairs is not None else [(r, v) for r in roads for v in speeds]
    todo = [(s, r, v) for s in settings for r, v in scenarios if _key(s.alpha, s.d_min, s.d_max, r, v) not in done]
    new_file = not path.exists()
    with dask_client(scheduler, workers) as client:
        refs = dict(zip(scenarios, client.gather(client.map(passive_rms, *zip(*scenarios, strict=True))),
                        strict=True))
        futures = [client.submit(run_one, s, r, v, refs[(r, v)], pure=False) for s, r, v in todo]
        with path.open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS)
            if new_file:
                w.writeheader()
            for n, fut in enumerate(as_completed(futures), start=1):
                w.writerow(fut.result())
                fh.flush()  # resumable: every finished run is on disk
                if progress:
                    progress(n, len(futures))
    return _done(path)


def summarize(rows: Sequence[dict[str, str]]) -> tuple[list[dict], dict]:
    """Best setting per scenario, and the single setting with the best mean change over all scenarios."""
    per: dict[tuple, dict] = {}
    by_setting: dict[tuple, list[float]] = {}
    for r in rows:
        change = float(r["rms_change_pct"])
        scen = (r["road"], float(r["speed_kmh"]))
        setting = (float(r["alpha"]), float(r["d_min"]), float(r["d_max"]))
        if scen not in per or change < per[scen]["rms_change_pct"]:
            per[scen] = {"road": scen[0], "speed_kmh": scen[1], "alpha": setting[0], "d_min": setting[1],
                         "d_max": setting[2], "rms_change_pct": change}
        by_setting.setdefault(setting, []).append(change)
    n_scen = len(per)
    complete = {k: v for k, v in by_setting.items() if len(v) == n_scen}
    best = min(complete, key=lambda k: np.mean(complete[k]))
    glob = {"alpha": best[0], "d_min": best[1], "d_max": best[2], "mean_change_pct": float(np.mean(complete[best])),
            "worst_change_pct": float(np.max(complete[best]))}
    return sorted(per.values(), key=lambda d: (d["road"], d["speed_kmh"])), glob
