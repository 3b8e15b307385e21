"""``rig evaluate-sensor --set thesis|tuning|held-out``: a sensor's accuracy on every scenario of a road set.

Why per set: the thesis's random split scores a sensor on samples of the runs it was trained on
(a predictor that only interpolates the training targets in time reaches R^2 0.81 there). On a
set, each scenario is a fresh passive drive (10 s lead dropped) and every row says whether the
model was trained on that road (``in_sample``, from the model's metadata: rig/sensor/provenance.py).
``sensor_metrics.csv`` has the columns model, set, scenario, corner, rmse, r2, in_sample, variant,
truth_rms.

Variants (``variant``): ``nominal`` (the reference car, exact sensors), ``noise`` (the
``production`` sensor-error profile of plant/sensor_profiles.py, each scenario its own biases),
``payload`` (+250 kg) and ``tyre`` (tyre stiffness -10 %): the car and its sensors as they differ
from the one a model was tuned on.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from common.stats import rms as rms_of
from dbc.vocabulary import CORNERS
from ecu.derived_inputs import KF_INPUTS
from ecu.virtual_sensor import VirtualSensor
from ecu.wheelbase_preview import PREVIEW_INPUTS
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.sensor.evaluate import (
    LEAD_S,
    SensorEvaluationError,
    check_duration,
    predict,
    predict_with_true_preview,
    scored,
)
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
    variant: str = "nominal"
    truth_rms: float = float("nan")
    """RMS of the true velocity [m/s]: a corner that hardly moves has an R^2 of no meaning (see MOVING_RMS_MPS)."""


MOVING_RMS_MPS = 0.02
"""A corner whose true velocity stays below this RMS [m/s] barely moves (the far side of a one-sided pothole):
its R^2 divides by almost nothing (-300 for an error of 0.03 m/s), so summaries also give the mean without it."""

VARIANTS = ("nominal", "noise", "payload", "tyre")
PAYLOAD_KG = 250.0
TYRE_STIFFNESS_FACTOR = 0.9
NOISE_SEED = 900_000
"""Test-time sensor-error seeds start here, far from the corpus's per-scenario training seeds."""


def scenario_errors(profile: str, k: int):
    """The sensor errors of scenario ``k`` of a set under ``profile`` (None for ``exact``): seed NOISE_SEED + k,
    the one draw every evaluation uses (the noise variant, the in-loop drives, the comfort protocol)."""
    from plant.sensor_profiles import EXACT, sensor_profile

    return None if profile == EXACT else sensor_profile(profile, NOISE_SEED + k)


def corner_rows(model: str | Path, set_name: str, scenario: str, truth: np.ndarray, est: np.ndarray,
                in_sample: bool, variant: str) -> list[SetSensorRow]:
    """The four rows of one scored drive (``truth`` and ``est`` (n, 4), FL FR RL RR)."""
    return [SetSensorRow(str(model), set_name, scenario, c, rmse(truth[:, i], est[:, i]), r2(truth[:, i], est[:, i]),
                         in_sample, variant, rms_of(truth[:, i])) for i, c in enumerate(CORNERS)]


def variant_simulator(road, scenario: Scenario, variant: str, k: int) -> Simulator:
    """The plant of one evaluation drive in ``variant`` (k: the scenario's position, for the noise seed)."""
    from plant.vehicle_params import VehicleParams

    if variant not in VARIANTS:
        raise ValueError(f"unknown variant '{variant}': use {', '.join(VARIANTS)}")
    vp = VehicleParams()
    if variant == "payload":
        vp = vp.with_payload(PAYLOAD_KG)
    elif variant == "tyre":
        vp = vp.with_tyre_stiffness_factor(TYRE_STIFFNESS_FACTOR)
    errors = scenario_errors("production", k) if variant == "noise" else None
    return Simulator(road, scenario, vehicle=vp, sensor_errors=errors)


KALMAN = "kalman"
"""The model name of the physics baseline: the ECU's causal quarter-car filter with the true parameters."""


class KalmanSensor:
    """The quarter-car filter in the virtual sensor's shape (its inputs are the ECU's ``kf_zu_dot_*``)."""

    input_names = KF_INPUTS
    window = 1

    def reset(self) -> None:
        """Nothing to forget: the filter runs over the whole drive (ecu/derived_inputs.py)."""

    def estimate(self, features: np.ndarray):
        from ecu.virtual_sensor import Estimate

        x = np.asarray(features, dtype=np.float64)
        return Estimate(x, np.isfinite(x))


def _load(model: str | Path):
    from rig.sensor.provenance import TrainingSet

    if str(model) == KALMAN:
        return KalmanSensor(), TrainingSet(frozenset(), frozenset())
    return VirtualSensor.load(model), training_set(model)


@dataclass(frozen=True)
class SetDrive:
    """One scored drive of a set: the true and estimated wheel velocities (n, 4) [m/s], FL FR RL RR."""

    label: str
    truth: np.ndarray
    est: np.ndarray
    in_sample: bool


def set_drives(model: str | Path, set_name: str, duration_s: float = 30.0, variant: str = "nominal",
               true_preview: bool = False) -> Iterator[SetDrive]:
    """Yield each scenario of ``set_name`` as a :class:`SetDrive`: a passive drive, the sensor fed the plant's
    sensor channels, the lead and the rows without an estimate dropped: the offline figures of a set
    (``rig evaluate-sensor --set``, rig/sensor/mode_split.py; the in-loop ones drive the ECU: in_loop.py).

    ``true_preview``: the wheelbase preview fed the true front velocities instead of the model's own
    estimates (:func:`rig.sensor.evaluate.predict_with_true_preview`: not a sensor). The arguments are
    checked before the first drive.
    """
    from rig.comfort.sets import scenarios

    check_duration(duration_s)
    sensor, seen = _load(model)
    if true_preview and not any(n in PREVIEW_INPUTS for n in sensor.input_names):
        raise SensorEvaluationError(f"{Path(str(model)).name} reads no wheelbase preview: a true preview changes "
                                    "nothing; give a model that reads preview_zu_dot_rl and _rr")
    return _drives(sensor, seen, scenarios(set_name), duration_s, variant, true_preview)


def _drives(sensor, seen, set_scenarios, duration_s: float, variant: str, true_preview: bool) -> Iterator[SetDrive]:
    """The drives of :func:`set_drives`, one at a time (a generator: its arguments were checked before)."""
    for k, sc in enumerate(set_scenarios):
        road = make_road(sc.road, length_m=road_length_for(sc.speed_kmh, duration_s))
        sim = variant_simulator(road, Scenario(speed_kmh=sc.speed_kmh, duration_s=duration_s), variant, k)
        res = sim.run().window(LEAD_S)
        sensor.reset()
        columns = {n: res[n] for n in res.names}
        truth = np.column_stack([res[f"zu_dot_{c}"] for c in CORNERS])
        est = predict_with_true_preview(sensor, columns, truth[:, :2]) if true_preview else predict(sensor, columns)
        label = f"{sc.road}@{sc.speed_kmh:g}"
        ok = scored(est, label)  # a temporal model's first cycles have no estimate yet
        yield SetDrive(label, truth[ok], est[ok], seen.covers(sc.road))


def evaluate_on_set(model: str | Path, set_name: str, duration_s: float = 30.0,
                    progress: Callable[[str], None] | None = None,
                    variants: tuple[str, ...] = ("nominal",)) -> list[SetSensorRow]:
    """Every scenario of ``set_name`` driven passive, the sensor fed the plant's sensor channels."""
    check_duration(duration_s)
    rows = []
    for variant in variants:
        for drive in set_drives(model, set_name, duration_s, variant):
            rows += corner_rows(model, set_name, drive.label, drive.truth, drive.est, drive.in_sample, variant)
            if progress:
                progress(f"{drive.label} ({variant})")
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
    lines: list[str] = []
    for variant in dict.fromkeys(r.variant for r in rows):
        part = [r for r in rows if r.variant == variant]
        lines += [f"### Virtual sensor on the {part[0].set} set, {variant} ({part[0].model})", "",
                  "| scenario | RMSE [m/s] (mean of corners) | R^2 (mean of corners) | R^2 (worst corner) "
                  "| in-sample |",
                  "|---|---|---|---|---|"]
        for scen in dict.fromkeys(r.scenario for r in part):
            sel = [r for r in part if r.scenario == scen]
            lines.append(f"| {scen} | {np.mean([r.rmse for r in sel]):.4f} | {np.mean([r.r2 for r in sel]):.3f} | "
                         f"{min(r.r2 for r in sel):.3f} | {'yes' if sel[0].in_sample else 'no'} |")
        lines += ["", set_summary(part), ""]
    dest = out / "sensor_metrics.md"
    with atomic_path(dest) as tmp:
        tmp.write_text("\n".join(lines))
    return dest


def set_summary(rows: list[SetSensorRow]) -> str:
    """One line: RMSE mean, R^2 mean, median and worst over corners and scenarios, in-sample count."""
    r2s = np.array([r.r2 for r in rows])  # a corner with almost no motion can have an R^2 of -1e5: see the median
    moving = np.array([not r.truth_rms < MOVING_RMS_MPS for r in rows])
    return (f"Over the set: RMSE mean {np.mean([r.rmse for r in rows]):.4f} m/s; R^2 mean {np.mean(r2s):.3f}, "
            f"median {np.median(r2s):.3f}, worst {np.min(r2s):.3f}; over the {int(moving.sum())} corners that move "
            f"(true RMS >= {MOVING_RMS_MPS} m/s): R^2 mean {np.mean(r2s[moving]):.3f}, "
            f"worst {np.min(r2s[moving]):.3f}; "
            f"corners with R^2 > 0: {int(np.sum(r2s > 0))} of "
            f"{r2s.size}; in-sample scenarios {sum(r.in_sample for r in rows) // len(CORNERS)} of "
            f"{len(rows) // len(CORNERS)}.")
