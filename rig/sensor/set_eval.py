"""``rig evaluate-sensor --set thesis|tuning|held-out``: a sensor's accuracy on every scenario of a road set.

Why per set: the thesis's random split scores a sensor on samples of the runs it was trained on
(a predictor that only interpolates the training targets in time reaches R^2 0.81 there). On a
set, each scenario is a fresh passive drive (10 s lead dropped) and every row says whether the
model was trained on that road (``in_sample``, from the model's metadata: rig/sensor/provenance.py).
``sensor_metrics.csv`` has the columns model, set, scenario, corner, rmse, r2, in_sample.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from dbc.vocabulary import CORNERS
from ecu.virtual_sensor import VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.sensor.evaluate import LEAD_S, check_duration, predict, scored
from rig.sensor.metrics import r2, rmse
from rig.sensor.provenance import training_set


@dataclass(frozen=True)
class SetSensorRow:
    """One corner of one scenario: RMSE [m/s] and R^2 of the estimate against the truth."""

    model: str
    set: str
    scenario: str
    corner: str
    rmse: float
    r2: float
    in_sample: bool


def evaluate_on_set(model: str | Path, set_name: str, duration_s: float = 30.0,
                    progress: Callable[[str], None] | None = None) -> list[SetSensorRow]:
    """Every scenario of ``set_name`` driven passive, the sensor fed the plant's sensor channels."""
    from rig.comfort.sets import scenarios

    check_duration(duration_s)
    sensor = VirtualSensor.load(model)
    seen = training_set(model)
    rows = []
    for sc in scenarios(set_name):
        road = make_road(sc.road, length_m=road_length_for(sc.speed_kmh, duration_s))
        res = Simulator(road, Scenario(speed_kmh=sc.speed_kmh, duration_s=duration_s)).run().window(LEAD_S)
        sensor.reset()
        est = predict(sensor, {n: res[n] for n in res.names})
        label = f"{sc.road}@{sc.speed_kmh:g}"
        ok = scored(est, label)  # a temporal model's first cycles have no estimate yet
        for i, c in enumerate(CORNERS):
            y = res[f"zu_dot_{c}"][ok]
            rows.append(SetSensorRow(str(model), set_name, label, c, rmse(y, est[ok, i]), r2(y, est[ok, i]),
                                     seen.covers(sc.road)))
        if progress:
            progress(label)
    return rows


def write_set_report(rows: list[SetSensorRow], out: Path) -> Path:
    """sensor_metrics.csv and sensor_metrics.md (per scenario: mean RMSE and R^2 over the corners)."""
    out.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(asdict(rows[0])))
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in asdict(r).items()})
    with atomic_path(out / "sensor_metrics.csv") as tmp:
        tmp.write_text(buf.getvalue())
    lines = [f"### Virtual sensor on the {rows[0].set} set ({rows[0].model})", "",
             "| scenario | RMSE [m/s] (mean of corners) | R^2 (median of corners) | in-sample |", "|---|---|---|---|"]
    for scen in dict.fromkeys(r.scenario for r in rows):
        sel = [r for r in rows if r.scenario == scen]
        lines.append(f"| {scen} | {np.mean([r.rmse for r in sel]):.4f} | {np.median([r.r2 for r in sel]):.3f} | "
                     f"{'yes' if sel[0].in_sample else 'no'} |")
    r2s = np.array([r.r2 for r in rows])  # a median: a corner with almost no motion has an R^2 of -1e5
    lines += ["", f"Over the set: RMSE mean {np.mean([r.rmse for r in rows]):.4f} m/s, R^2 median "
              f"{np.median(r2s):.3f}, corners with R^2 > 0: {int(np.sum(r2s > 0))} of {r2s.size}; in-sample scenarios "
              f"{sum(r.in_sample for r in rows) // len(CORNERS)} of {len(rows) // len(CORNERS)}.", ""]
    dest = out / "sensor_metrics.md"
    with atomic_path(dest) as tmp:
        tmp.write_text("\n".join(lines))
    return dest
