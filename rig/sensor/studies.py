"""The thesis's ablations (Tables 2.5-2.7) and the stricter split by scenario.

Ablations train the front-left network (as the thesis's tables do) on input
sets that swap the steering signals, or keep only some of pitch, roll and yaw,
or the vertical acceleration only versus all three axes (on a sine-steering
dataset); plus the 512-256-128 network of the thesis's text and the 11-input
set without yaw rate.

The split by scenario trains on 11 of the 12 road-speed runs and tests on the
one left out, all 12 in turn: no neighbouring 100 Hz sample of the test run
can sit in the training set, unlike the random split.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from dbc.vocabulary import CORNERS
from ecu.contract import VIRTUAL_SENSOR_INPUTS
from rig.sensor.metrics import mae, r2, rmse
from rig.sensor.train import TrainConfig, train_mlp

STEERING = ("steer_wheel_angle", "steer_wheel_rate")
WHEELS = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")


@dataclass(frozen=True)
class Variant:
    """One row of an ablation table: a name, its inputs and (optionally) its hidden layers."""

    name: str
    inputs: tuple[str, ...]
    hidden: tuple[int, ...] | None = None


def _without(*names: str) -> tuple[str, ...]:
    return tuple(n for n in VIRTUAL_SENSOR_INPUTS if n not in names)


def table_2_5() -> list[Variant]:
    """Wheel steer angles against the driver's steering-wheel angle, rate, both."""
    rest = _without(*STEERING)
    return [Variant("Wheel steer angles", ("wheel_steer_angle_fl", "wheel_steer_angle_fr", *rest)),
            Variant("Driver steering wheel angle", ("steer_wheel_angle", *rest)),
            Variant("Driver steering velocity", ("steer_wheel_rate", *rest)),
            Variant("Steering wheel angle + velocity", (*STEERING, *rest))]


def table_2_6() -> list[Variant]:
    """Pitch, roll and yaw: angles, rates and combinations (steering, accel_z, wheel speeds always in)."""
    base = (*STEERING, "accel_z", *WHEELS)
    sets = {
        "Pitch angle": ("pitch_angle",), "Pitch rate": ("pitch_rate",),
        "Pitch angle + rate": ("pitch_angle", "pitch_rate"),
        "Roll angle": ("roll_angle",), "Roll rate": ("roll_rate",), "Roll angle + rate": ("roll_angle", "roll_rate"),
        "Yaw angle": ("yaw_angle",), "Yaw rate": ("yaw_rate",), "Yaw angle + rate": ("yaw_angle", "yaw_rate"),
        "(Pitch + roll) angle": ("pitch_angle", "roll_angle"), "(Pitch + roll) rate": ("pitch_rate", "roll_rate"),
        "(Pitch + roll) angle + rate": ("pitch_angle", "roll_angle", "pitch_rate", "roll_rate"),
    }
    return [Variant(name, (*base, *extra)) for name, extra in sets.items()]


def table_2_7() -> list[Variant]:
    """Vertical acceleration only against all three axes (sine-steering dataset)."""
    return [Variant("Acceleration Z-only", VIRTUAL_SENSOR_INPUTS),
            Variant("Acceleration all axes", ("accel_x", "accel_y", *VIRTUAL_SENSOR_INPUTS))]


def extra_variants() -> list[Variant]:
    """The two inconsistencies of the thesis, made explicit."""
    return [Variant("Table 2.3 network 256-128-1, 12 inputs", VIRTUAL_SENSOR_INPUTS),
            Variant("Text network 512-256-128-1, 12 inputs", VIRTUAL_SENSOR_INPUTS, (512, 256, 128)),
            Variant("11 inputs named in the text (no yaw rate)", _without("yaw_rate"))]


@dataclass(frozen=True)
class StudyRow:
    table: str
    variant: str
    corner: str
    val_rmse: float
    test_rmse: float
    r2: float
    mae: float


def _split_xy(data: dict[str, np.ndarray], inputs: Sequence[str], corner: str,
              mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.column_stack([data[n][mask] for n in inputs]), data[f"zu_dot_{corner}"][mask]


def run_variants(table: str, data: dict[str, np.ndarray], variants: Sequence[Variant], corner: str = "fl",
                 cfg: TrainConfig | None = None, progress: Callable[[str], None] | None = None) -> list[StudyRow]:
    """Train one network per variant on the random split; test metrics as the thesis reports them."""
    cfg = cfg or TrainConfig()
    rows = []
    masks = {s: data["split"] == s for s in ("train", "val", "test")}
    for v in variants:
        c = replace(cfg, hidden=v.hidden) if v.hidden else cfg
        xtr, ytr = _split_xy(data, v.inputs, corner, masks["train"])
        xva, yva = _split_xy(data, v.inputs, corner, masks["val"])
        xte, yte = _split_xy(data, v.inputs, corner, masks["test"])
        w = train_mlp(xtr, ytr, xva, yva, c)
        pv, pt = w.predict(xva)[:, 0], w.predict(xte)[:, 0]
        rows.append(StudyRow(table, v.name, corner, rmse(yva, pv), rmse(yte, pt), r2(yte, pt), mae(yte, pt)))
        if progress:
            progress(v.name)
    return rows


def leave_one_scenario_out(data: dict[str, np.ndarray], inputs: Sequence[str] = VIRTUAL_SENSOR_INPUTS,
                           corners: Sequence[str] = CORNERS, cfg: TrainConfig | None = None,
                           progress: Callable[[str], None] | None = None) -> list[StudyRow]:
    """Test on each scenario in turn after training on the others (validation: 20 % of the others, random)."""
    cfg = cfg or TrainConfig()
    rows = []
    rng = np.random.default_rng(cfg.seed)
    for sid in np.unique(data["scenario"]):
        test = data["scenario"] == sid
        others = np.flatnonzero(~test)
        val_idx = rng.choice(others, size=len(others) // 5, replace=False)
        val = np.zeros_like(test)
        val[val_idx] = True
        train = ~test & ~val
        for corner in corners:
            xtr, ytr = _split_xy(data, inputs, corner, train)
            xva, yva = _split_xy(data, inputs, corner, val)
            xte, yte = _split_xy(data, inputs, corner, test)
            w = train_mlp(xtr, ytr, xva, yva, cfg)
            pv, pt = w.predict(xva)[:, 0], w.predict(xte)[:, 0]
            rows.append(StudyRow("split by scenario", f"scenario {int(sid)}", corner, rmse(yva, pv), rmse(yte, pt),
                                 r2(yte, pt), mae(yte, pt)))
            if progress:
                progress(f"scenario {int(sid)} {corner}")
    return rows


def markdown(rows: Sequence[StudyRow], title: str, thesis: dict[str, tuple[float, ...]] | None = None) -> str:
    head = "| variant | corner | val RMSE [m/s] | test RMSE [m/s] | R^2 | MAE [m/s] |"
    sep = "|---|---|---|---|---|---|"
    if thesis:
        head += " thesis val / test RMSE, R^2, MAE |"
        sep += "---|"
    lines = [f"### {title}", "", head, sep]
    for r in rows:
        line = f"| {r.variant} | {r.corner.upper()} | {r.val_rmse:.4f} | {r.test_rmse:.4f} | {r.r2:.4f} | {r.mae:.4f} |"
        if thesis:
            t = thesis.get(r.variant)
            line += f" {t[0]:.4f} / {t[1]:.4f}, {t[2]:.4f}, {t[3]:.4f} |" if t else " - |"
        lines.append(line)
    return "\n".join(lines) + "\n"


THESIS_2_5 = {"Wheel steer angles": (0.1656, 0.1531, 0.8649, 0.1024),
              "Driver steering wheel angle": (0.1960, 0.1930, 0.7900, 0.1294),
              "Driver steering velocity": (0.2017, 0.2025, 0.7517, 0.1395),
              "Steering wheel angle + velocity": (0.1610, 0.1595, 0.8512, 0.1013)}
THESIS_2_6 = {"Pitch angle": (0.1140, 0.1166, 0.9207, 0.0757), "Pitch rate": (0.1154, 0.1140, 0.9258, 0.0761),
              "Pitch angle + rate": (0.0840, 0.0850, 0.9550, 0.0565), "Roll angle": (0.1200, 0.1180, 0.9200, 0.0800),
              "Roll rate": (0.1170, 0.1099, 0.9229, 0.0716), "Roll angle + rate": (0.0800, 0.0859, 0.9595, 0.0577),
              "Yaw angle": (0.1361, 0.1399, 0.8851, 0.0942), "Yaw rate": (0.1199, 0.1218, 0.9100, 0.0810),
              "Yaw angle + rate": (0.1035, 0.1014, 0.9405, 0.0681),
              "(Pitch + roll) angle": (0.0970, 0.0983, 0.9480, 0.0663),
              "(Pitch + roll) rate": (0.0780, 0.0889, 0.9533, 0.0648),
              "(Pitch + roll) angle + rate": (0.0500, 0.0535, 0.9844, 0.0360)}
THESIS_2_7 = {"Acceleration Z-only": (0.0530, 0.0658, 0.9824, 0.0393),
              "Acceleration all axes": (0.0501, 0.0555, 0.9870, 0.0294)}
