"""``rig evaluate-sensor``: score a virtual-sensor model folder the way the ECU runs it.

Predictions go through :class:`ecu.virtual_sensor.VirtualSensor` (onnxruntime),
so what is measured is exactly what the ECU would estimate. On a dataset: the
thesis's Table 2.4 (validation and test RMSE, R^2, MAE per corner). On a road
and speed (any road the plant knows, a ``.crg`` file included): the same
metrics over a fresh passive run, first 10 s dropped, and its time plots.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from dbc.vocabulary import CORNERS
from ecu.virtual_sensor import VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.sensor.metrics import CornerMetrics, mae, plot_time_series, r2, rmse, table_2_4_markdown
from rig.sensor.metrics import write_metrics_csv as _write_csv


def predict(sensor: VirtualSensor, columns: dict[str, np.ndarray], mask: np.ndarray | None = None) -> np.ndarray:
    """Estimates (n, 4) for the rows of ``columns`` (batched through the ECU's own sessions)."""
    x = np.column_stack([columns[n] if mask is None else columns[n][mask] for n in sensor.input_names])
    return np.array([sensor.estimate(row).zu_dot for row in x])


def evaluate_on_dataset(sensor: VirtualSensor, data: dict[str, np.ndarray]) -> list[CornerMetrics]:
    val, test = data["split"] == "val", data["split"] == "test"
    p_val, p_test = predict(sensor, data, val), predict(sensor, data, test)
    rows = []
    for i, c in enumerate(CORNERS):
        yv, yt = data[f"zu_dot_{c}"][val], data[f"zu_dot_{c}"][test]
        rows.append(CornerMetrics(c, "random", rmse(yv, p_val[:, i]), rmse(yt, p_test[:, i]), r2(yt, p_test[:, i]),
                                  mae(yt, p_test[:, i])))
    return rows


def evaluate_on_road(sensor: VirtualSensor, road_spec: str, speed_kmh: float, duration_s: float,
                     out: Path, road_repeat: str | int = "auto") -> list[CornerMetrics]:
    """A fresh passive run; every sample after 10 s counts (there is no split: the road is new data)."""
    road = make_road(road_spec, length_m=road_length_for(speed_kmh, duration_s), repeat=road_repeat)
    res = Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s)).run().window(10.0)
    cols = {n: res[n] for n in res.names}
    est = predict(sensor, cols)
    rows = []
    for i, c in enumerate(CORNERS):
        y = res[f"zu_dot_{c}"]
        rows.append(CornerMetrics(c, f"{road.name}@{speed_kmh:g}", float("nan"), rmse(y, est[:, i]),
                                  r2(y, est[:, i]), mae(y, est[:, i])))
    t = res["time"]
    keep = t < t[0] + 5.0
    truth = {c: res[f"zu_dot_{c}"][keep] for c in CORNERS}
    estimate = {c: est[keep, i] for i, c in enumerate(CORNERS)}
    plot_time_series(t[keep], truth, estimate, CORNERS, out / f"sensor_{road.name}_{speed_kmh:g}kmh.png",
                     f"Virtual sensor on {road.name} at {speed_kmh:g} km/h (passive)")
    return rows


def write_report(rows: list[CornerMetrics], out: Path, title: str, model: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(rows, out / "sensor_metrics.csv", model=model)
    dest = out / "sensor_metrics.md"
    with atomic_path(dest) as tmp:
        tmp.write_text(table_2_4_markdown(rows, title))
    return dest
