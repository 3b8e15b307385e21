"""``rig evaluate-sensor --road``: the sensor beside the ECU's quarter-car filter, exact signals and real ones.

Why both, on any road a user brings (a measured ``.crg`` surface above all): with exact signals the
filter's error scales with the road, while a corpus sensor's has a floor of about 0.011 m/s (it was
trained with production sensor errors on, and has learned not to trust small signals). So on a smooth
road the shipped sensor scores below the filter with exact signals: on ISO 8608 class A, the
standard's smoothest class, the wheels move 0.018 m/s RMS at 20 km/h (docs/virtual-sensor.md). With
the production sensor errors on, the filter's error rises to 0.07-0.12 m/s, and the sensor is the
better one on every road measured. What the filter suffers from is the rate gyros' white noise: it
forms each corner's acceleration with a backward difference of the roll and pitch rates. On that
road the biases alone move its error from 0.0092 to 0.0119 m/s, the noise alone to 0.055. A figure
for one of the two conditions alone would mislead either way.

Each variant is one fresh passive drive (the first 10 s dropped), shared by the two estimators;
``road_comparison.csv`` has the columns model, variant, corner, rmse, r2, truth_rms.
"""

from __future__ import annotations

import csv
import io
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from common.stats import rms as rms_of
from dbc.vocabulary import CORNERS
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from rig.sensor.evaluate import LEAD_S, check_duration, predict, scored
from rig.sensor.metrics import r2, rmse
from rig.sensor.set_eval import KALMAN, KalmanSensor, variant_simulator

ROAD_VARIANTS = ("nominal", "noise")
"""The variants ``--road`` drives by default: exact signals, and the production sensor errors."""


@dataclass(frozen=True)
class RoadComparisonRow:
    """One estimator on one corner of one drive: RMSE [m/s], R^2, and how much the corner moved [m/s RMS]."""

    model: str
    variant: str
    corner: str
    rmse: float
    r2: float
    truth_rms: float


def road_drives(road, speed_kmh: float, duration_s: float, variants: tuple[str, ...]) -> dict:
    """One fresh passive drive per variant on ``road`` (a built road), lead-in dropped, by variant name."""
    check_duration(duration_s)
    scenario = Scenario(speed_kmh=speed_kmh, duration_s=duration_s)
    return {v: variant_simulator(road, scenario, v, 0).run().window(LEAD_S) for v in dict.fromkeys(variants)}


def compare_drives(sensor, model: str, label: str, drives: dict) -> list[RoadComparisonRow]:
    """``sensor`` (named ``model``) and the filter scored on each drive of :func:`road_drives`."""
    rows: list[RoadComparisonRow] = []
    for variant, res in drives.items():
        cols = {n: res[n] for n in res.names}
        truth = np.column_stack([res[f"zu_dot_{c}"] for c in CORNERS])
        for name, estimator in ((model, sensor), (KALMAN, KalmanSensor())):
            estimator.reset()
            est = predict(estimator, cols)
            ok = scored(est, f"{label} ({variant})")
            rows += [RoadComparisonRow(name, variant, c, rmse(truth[ok, i], est[ok, i]), r2(truth[ok, i], est[ok, i]),
                                       rms_of(truth[ok, i])) for i, c in enumerate(CORNERS)]
    return rows


def compare_on_road(sensor, model: str, road_spec: str, speed_kmh: float, duration_s: float,
                    variants: tuple[str, ...] = ROAD_VARIANTS,
                    road_repeat: str | int = "auto") -> list[RoadComparisonRow]:
    """``sensor`` (a loaded :class:`~ecu.virtual_sensor.VirtualSensor` named ``model``) and the filter, per variant."""
    road = make_road(road_spec, length_m=road_length_for(speed_kmh, duration_s), repeat=road_repeat)
    drives = road_drives(road, speed_kmh, duration_s, variants)
    return compare_drives(sensor, model, f"{road.name} at {speed_kmh:g} km/h", drives)


def comparison_markdown(rows: list[RoadComparisonRow], title: str) -> str:
    """One line per variant and estimator: R^2 per corner, mean R^2, mean RMSE and the wheels' motion."""
    lines = [f"## {title}: against the ECU's quarter-car filter", "",
             "`kalman` is the ECU's causal quarter-car filter with the true parameters; `noise` drives with the "
             "production sensor errors (plant/sensor_profiles.py), `nominal` with exact signals.", "",
             "| variant | model | " + " | ".join(f"R^2 {c.upper()}" for c in CORNERS)
             + " | R^2 mean | RMSE mean [m/s] | true RMS mean [m/s] |",
             "|---|---|" + "---|" * (len(CORNERS) + 3)]
    keys = list(dict.fromkeys((r.variant, r.model) for r in rows))
    for variant, model in keys:
        sel = [r for r in rows if (r.variant, r.model) == (variant, model)]
        lines.append(f"| {variant} | {model} | " + " | ".join(f"{r.r2:.3f}" for r in sel)
                     + f" | {np.mean([r.r2 for r in sel]):.3f} | {np.mean([r.rmse for r in sel]):.4f} | "
                     f"{np.mean([r.truth_rms for r in sel]):.4f} |")
    return "\n".join(lines) + "\n"


def write_comparison(rows: list[RoadComparisonRow], out: Path, title: str) -> Path:
    """road_comparison.csv and road_comparison.md in ``out`` (each written atomically); returns the .md."""
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=[f.name for f in fields(RoadComparisonRow)], lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in asdict(r).items()})
    with atomic_path(out / "road_comparison.csv") as tmp:
        tmp.write_text(buf.getvalue())
    dest = out / "road_comparison.md"
    with atomic_path(dest) as tmp:
        tmp.write_text(comparison_markdown(rows, title))
    return dest
