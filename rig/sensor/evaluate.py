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
from rig.comfort.runs import LEAD_S  # the flat lead-in every road starts with: not scored
from rig.errors import RigError
from rig.sensor.metrics import CornerMetrics, mae, plot_time_series, r2, rmse, table_2_4_markdown
from rig.sensor.metrics import write_metrics_csv as _write_csv

MIN_SCORED_S = 2.0
"""A run must score at least this long after the lead-in [s]: fewer samples make RMSE and R^2 noise."""


class SensorEvaluationError(RigError, ValueError):
    """A sensor evaluation that cannot give a meaningful figure (too short a run); one line for the user."""


def check_duration(duration_s: float) -> None:
    """Refuse a run too short to score (the lead-in is dropped, a temporal model needs its window)."""
    if duration_s < LEAD_S + MIN_SCORED_S:
        raise SensorEvaluationError(f"--duration {duration_s:g} s is too short: the first {LEAD_S:g} s are the flat "
                                    f"lead-in and are not scored; give at least {LEAD_S + MIN_SCORED_S:g} s")


def scored(est: np.ndarray, label: str) -> np.ndarray:
    """The rows with an estimate (a temporal model's first cycles have none); refuses a run with none."""
    ok = np.all(np.isfinite(est), axis=1)
    if int(ok.sum()) < 2:
        raise SensorEvaluationError(f"{label}: the model gave an estimate for {int(ok.sum())} sample(s); "
                                    "give a longer --duration")
    return ok


def with_derived_inputs(sensor: VirtualSensor, columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """``columns`` plus the inputs the ECU derives itself, computed over the time-ordered run.

    The ECU's last command is the run's ``command_current_*`` columns where the run has them (a corpus
    run), else the passive-equivalent current (what the ECU commands with a passive car in the loop).
    """
    from ecu.derived_inputs import derived_columns, filter_calibration, is_derived

    if not any(is_derived(n) and n not in columns for n in sensor.input_names):
        return columns
    qc = filter_calibration(getattr(sensor, "metadata", {}))
    return {**columns, **derived_columns(columns, names=sensor.input_names, qc=qc)}


def predict(sensor: VirtualSensor, columns: dict[str, np.ndarray], mask: np.ndarray | None = None) -> np.ndarray:
    """Estimates (n, 4) for the rows of ``columns`` (batched through the ECU's own sessions)."""
    from ecu.wheelbase_preview import PREVIEW_INPUTS

    columns = with_derived_inputs(sensor, columns)
    if any(n in PREVIEW_INPUTS for n in sensor.input_names):
        est = predict_fed_back(sensor, columns)
        return est if mask is None else est[mask]
    x = np.column_stack([columns[n] if mask is None else columns[n][mask] for n in sensor.input_names])
    return np.array([sensor.estimate(row).zu_dot for row in x])


def predict_fed_back(sensor: VirtualSensor, columns: dict[str, np.ndarray]) -> np.ndarray:
    """Estimates (n, 4) of a model that reads its own past estimates (the wheelbase preview), row by row.

    Why not batched: the preview of a row is the model's own front estimate of an earlier row, so the
    rows depend on each other exactly as the ECU's cycles do; this loop runs the ECU's
    :class:`~ecu.wheelbase_preview.WheelbasePreview` and falls back to the filter's estimate as the ECU does.
    ``columns`` is one time-ordered run with the derived inputs (see :func:`with_derived_inputs`).
    """
    from ecu.derived_inputs import KF_INPUTS, SPEED_INPUT, derived_columns, filter_calibration
    from ecu.wheelbase_preview import PREVIEW_INPUTS, WheelbasePreview

    n = len(columns["accel_z"])
    names = sensor.input_names
    x = np.column_stack([np.zeros(n) if k in PREVIEW_INPUTS else np.asarray(columns[k], dtype=np.float64)
                         for k in names])
    cols = [names.index(k) for k in PREVIEW_INPUTS]
    if SPEED_INPUT not in columns or KF_INPUTS[0] not in columns:  # the delay needs the speed, the fall-back the filter
        columns = {**columns, **derived_columns(columns, names=names,
                                                qc=filter_calibration(getattr(sensor, "metadata", {})))}
    speed = columns[SPEED_INPUT]
    kf = np.column_stack([columns[k] for k in KF_INPUTS[:2]])
    preview = WheelbasePreview()
    out = np.empty((n, 4))
    for k in range(n):
        x[k, cols] = preview.value(float(speed[k]))
        out[k] = sensor.estimate(x[k]).zu_dot
        fl, fr = out[k, 0], out[k, 1]
        preview.record(*((float(fl), float(fr)) if np.isfinite(fl) and np.isfinite(fr) else map(float, kf[k])))
    return out


def predict_with_true_preview(sensor: VirtualSensor, columns: dict[str, np.ndarray],
                              front_truth: np.ndarray) -> np.ndarray:
    """Estimates (n, 4) with the wheelbase preview fed the true front velocities (n, 2: FL, FR) [m/s].

    Not a sensor: no ECU knows the truth. It estimates what the model would give if its own front
    estimates, which the ECU feeds back one wheelbase later, were exact; not a strict bound, since the
    model was trained on the truth plus noise (on a few drives its own preview scores a little higher).
    ``columns`` is one time-ordered run; a model without preview inputs is refused.
    """
    from ecu.derived_inputs import SPEED_INPUT
    from ecu.wheelbase_preview import PREVIEW_INPUTS, preview_columns

    if not any(n in PREVIEW_INPUTS for n in sensor.input_names):
        raise SensorEvaluationError("this model reads no wheelbase preview: a true preview changes nothing")
    columns = with_derived_inputs(sensor, columns)  # a preview model reads derived inputs: the speed is among them
    preview = preview_columns(front_truth, columns[SPEED_INPUT])
    x = np.column_stack([preview[:, PREVIEW_INPUTS.index(k)] if k in PREVIEW_INPUTS else columns[k]
                         for k in sensor.input_names])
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
    """A fresh passive run; every sample after 10 s with an estimate counts (the road is new data).

    A temporal model has no estimate for its first window - 1 cycles: those rows are not scored
    (before, their NaN made every metric NaN).
    """
    road = make_road(road_spec, length_m=road_length_for(speed_kmh, duration_s), repeat=road_repeat)
    check_duration(duration_s)  # after the road: a bad road file is the first thing to hear about
    res = Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s)).run().window(LEAD_S)
    return score_road_drive(sensor, road.name, speed_kmh, res, out)


def score_road_drive(sensor: VirtualSensor, road_name: str, speed_kmh: float, res, out: Path) -> list[CornerMetrics]:
    """Table 2.4's metrics and the time plot of one passive drive ``res`` (its lead-in already dropped)."""
    cols = {n: res[n] for n in res.names}
    sensor.reset()
    est = predict(sensor, cols)
    ok = scored(est, f"{road_name} at {speed_kmh:g} km/h")
    rows = []
    for i, c in enumerate(CORNERS):
        y = res[f"zu_dot_{c}"][ok]
        e = est[ok, i]
        rows.append(CornerMetrics(c, f"{road_name}@{speed_kmh:g}", float("nan"), rmse(y, e), r2(y, e), mae(y, e)))
    t = res["time"]
    keep = t < t[0] + 5.0
    truth = {c: res[f"zu_dot_{c}"][keep] for c in CORNERS}
    estimate = {c: est[keep, i] for i, c in enumerate(CORNERS)}
    plot_time_series(t[keep], truth, estimate, CORNERS, out / f"sensor_{road_name}_{speed_kmh:g}kmh.png",
                     f"Virtual sensor on {road_name} at {speed_kmh:g} km/h (passive)")
    return rows


def write_report(rows: list[CornerMetrics], out: Path, title: str, model: str) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(rows, out / "sensor_metrics.csv", model=model)
    dest = out / "sensor_metrics.md"
    with atomic_path(dest) as tmp:
        tmp.write_text(table_2_4_markdown(rows, title))
    return dest
