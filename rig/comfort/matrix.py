"""The thesis's scenario matrix run offline: four roads x three speeds (Table 2.2 durations).

Every scenario is an independent plant run; results are written one Parquet
file per scenario plus a summary table, each atomically, so an interrupted run
keeps every scenario it finished.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from common.atomic_io import atomic_path
from plant.roads.registry import make_road
from plant.scenario import THESIS_DURATIONS_S, Scenario
from plant.sim_result import SimResult
from plant.simulator import Simulator

ROAD_LENGTH_M = 250.0
SUMMARY_FIELDS = ("road", "speed_kmh", "duration_s", "az_cog_rms_mps2", "az_cog_min_mps2", "az_cog_max_mps2",
                  "tyre_load_variation_fl", "tyre_load_variation_rl", "susp_travel_peak_fl_m",
                  "susp_travel_peak_rl_m", "airborne_fraction_fl", "airborne_fraction_rl")


@dataclass(frozen=True)
class MatrixEntry:
    road: str
    speed_kmh: float
    duration_s: float


def thesis_matrix() -> list[MatrixEntry]:
    """The twelve road-speed scenarios with their Table 2.2 collection times."""
    return [MatrixEntry(road, v, t) for road, by_speed in THESIS_DURATIONS_S.items() for v, t in by_speed.items()]


def run_matrix(entries: list[MatrixEntry], damper_mode: str = "passive",
               drop_first_s: float = 10.0) -> Iterator[tuple[MatrixEntry, SimResult]]:
    """Yield each scenario's result (first ``drop_first_s`` seconds dropped, as the thesis)."""
    roads = {}
    for e in entries:
        if e.road not in roads:
            roads[e.road] = make_road(e.road, length_m=ROAD_LENGTH_M)
        sim = Simulator(roads[e.road], Scenario(speed_kmh=e.speed_kmh, duration_s=e.duration_s,
                                                 damper_mode=damper_mode))
        yield e, sim.run().window(drop_first_s)


def write_summary(rows: list[dict[str, float | str]], path: Path) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=SUMMARY_FIELDS, extrasaction="ignore")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())
