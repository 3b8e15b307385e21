"""Where a virtual sensor's error lies among the body's four modes of wheel motion.

Why: the four wheel velocities split into heave (FL + FR + RL + RR), roll (FL - FR + RL - RR), pitch
(FL + FR - RL - RR) and warp (FL - FR - RL + RR), each divided by 2 so that the split is orthonormal
(the squared errors of the four modes add up to those of the four corners). The body is moved by the
suspension forces of the first three; a warp pattern's forces cancel on it (exactly so when front and
rear springs and dampers are alike; the reference car's rear ones are stiffer, so a little warp leaks
into roll), so a body IMU hardly sees it, and what the sensor learns of it comes mostly through the
wheelbase preview (ecu/wheelbase_preview.py). The split says how much of a sensor's error is that
mode, and what each corner's R^2 would be if the warp error alone were gone and the other three stayed
as they are, and the other way round, with only the warp error left. The two shortfalls add up only
about (exactly when every corner's truth has the same variance), and taking the warp error away can
lower a single corner's R^2 where the two parts of its error had cancelled.

    python -m rig.sensor.mode_split [--model ecu/models/hybrid-preview] [--set thesis] [--variant nominal]
                                    [--true-preview] [--csv FILE]

prints one row per scenario: the corners' R^2 mean; each mode's share of that drive's squared error
(heave / roll / pitch / warp); each mode's own R^2 ('-' where the road does not excite the mode: its
true RMS below 0.02 m/s, as roll and warp on a road alike left and right); the corners' R^2 mean
without the warp error and with only it. Then the set: mean and worst corner each way, over every
corner and over the corners that move, and warp's share of the squared error, as the mean of the
scenarios' shares and as its share of the whole set's. Variants as ``rig evaluate-sensor --set``:
nominal (exact sensors), noise (production sensor errors), payload (+250 kg), tyre (stiffness -10 %).
"""

from __future__ import annotations

import argparse
import csv
import io
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from common.cli import OneLineArgumentParser, positive_float, run_cli
from common.stats import rms
from dbc.vocabulary import CORNERS
from rig.sensor.set_eval import MOVING_RMS_MPS  # a mode below it is not excited (roll, warp on a symmetric road)

MODES = ("heave", "roll", "pitch", "warp")

MODE_MATRIX = np.array([[1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]], dtype=np.float64) / 2.0
"""Rows: the modes of MODES; columns: the corners FL FR RL RR. Orthonormal and symmetric (its own inverse)."""


@dataclass(frozen=True)
class ModeSplit:
    """One drive's error split by mode. Shares add up to 1 (all 0 for an exact estimate); R^2 per mode and per
    corner (FL FR RL RR)."""

    scenario: str
    error_share: tuple[float, float, float, float]
    mode_r2: tuple[float, float, float, float]
    corner_r2: tuple[float, float, float, float]
    corner_r2_without_warp: tuple[float, float, float, float]
    corner_r2_warp_only: tuple[float, float, float, float]
    """Each corner's R^2 with only the warp error left (heave, roll and pitch estimated exactly)."""
    corner_truth_rms: tuple[float, float, float, float]
    """Each corner's true RMS velocity [m/s]: the summary's figures over moving corners leave the still ones out."""
    squared_error: tuple[float, float, float, float]
    """Each mode's summed squared error [m^2/s^2] (for the set's pooled shares)."""


def _r2(y: np.ndarray, err: np.ndarray, still_below_mps: float = 0.0) -> np.ndarray:
    """R^2 per column for an error ``err`` on a truth ``y``; nan where the truth's RMS is below
    ``still_below_mps`` (a mode a symmetric road does not excite: its R^2 would divide by nothing)."""
    var = np.var(y, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = 1.0 - np.mean(err**2, axis=0) / var
    moving = np.array([rms(y[:, i]) >= still_below_mps for i in range(y.shape[1])])
    return np.where((var > 0) & moving, r2, np.nan)


def split(scenario: str, truth: np.ndarray, est: np.ndarray) -> ModeSplit:
    """The split of one drive; ``truth`` and ``est`` (n, 4) [m/s], FL FR RL RR."""
    truth, est = np.asarray(truth, dtype=np.float64), np.asarray(est, dtype=np.float64)
    if truth.shape != est.shape or truth.ndim != 2 or truth.shape[1] != 4 or truth.shape[0] < 2:
        raise ValueError(f"truth and estimate must be the same (n, 4) arrays, n >= 2; got {truth.shape} and "
                         f"{est.shape}")
    err = est - truth
    err_modes, truth_modes = err @ MODE_MATRIX.T, truth @ MODE_MATRIX.T
    per_mode = np.sum(err_modes**2, axis=0)
    total = float(np.sum(per_mode))
    share = per_mode / total if total > 0 else np.zeros(4)
    err_without_warp = (err_modes * np.array([1.0, 1.0, 1.0, 0.0])) @ MODE_MATRIX
    err_warp_only = err - err_without_warp
    mode_r2 = _r2(truth_modes, err_modes, MOVING_RMS_MPS)
    return ModeSplit(scenario, _four(share), _four(mode_r2), _four(_r2(truth, err)),
                     _four(_r2(truth, err_without_warp)), _four(_r2(truth, err_warp_only)),
                     _four(np.array([rms(truth[:, i]) for i in range(4)])), _four(per_mode))


def _four(a: np.ndarray) -> tuple[float, float, float, float]:
    return tuple(float(x) for x in a)  # type: ignore[return-value]


def split_set(model: str | Path, set_name: str, variant: str = "nominal", duration_s: float = 30.0,
              true_preview: bool = False) -> list[ModeSplit]:
    """Every scenario of a road set driven as ``rig evaluate-sensor --set`` drives it, split by mode
    (``true_preview``: the preview fed the truth, a bound: :func:`rig.sensor.set_eval.set_drives`)."""
    from rig.sensor.set_eval import set_drives

    return [split(d.label, d.truth, d.est) for d in set_drives(model, set_name, duration_s, variant, true_preview)]


def table(rows: Sequence[ModeSplit]) -> str:
    """A Markdown table of the rows and a summary of the whole set (see the module docstring)."""
    lines = ["| scenario | R^2 mean | error share heave / roll / pitch / warp | R^2 of each mode "
             "| R^2 mean without the warp error | with only the warp error |", "|---|---|---|---|---|---|"]
    for r in rows:
        shares = " / ".join(f"{x:.2f}" for x in r.error_share)
        mode_r2 = " / ".join("-" if np.isnan(x) else f"{x:.2f}" for x in r.mode_r2)
        lines.append(f"| {r.scenario} | {np.mean(r.corner_r2):.3f} | {shares} | {mode_r2} "
                     f"| {np.mean(r.corner_r2_without_warp):.3f} | {np.mean(r.corner_r2_warp_only):.3f} |")
    if any(np.isnan(x) for r in rows for x in r.mode_r2):
        lines += ["", f"'-': the road does not excite that mode (its true RMS below {MOVING_RMS_MPS} m/s)."]
    every = np.array([r.corner_r2 for r in rows])
    without = np.array([r.corner_r2_without_warp for r in rows])
    only = np.array([r.corner_r2_warp_only for r in rows])
    moving = np.array([r.corner_truth_rms for r in rows]) >= MOVING_RMS_MPS
    pooled = np.sum([r.squared_error for r in rows], axis=0)
    warp_pooled = float(pooled[3] / pooled.sum()) if pooled.sum() > 0 else 0.0

    def each_way(sel: np.ndarray) -> str:
        return (f"R^2 mean {every[sel].mean():.3f}, worst corner {every[sel].min():.3f}; without the warp error "
                f"{without[sel].mean():.3f} (worst {without[sel].min():.3f}); with only the warp error "
                f"{only[sel].mean():.3f} (worst {only[sel].min():.3f})")

    lines += ["", f"Over the set ({len(rows)} scenarios, {every.size} corners): {each_way(np.ones_like(moving))}.",
              f"Over the {int(moving.sum())} corners that move (true RMS >= {MOVING_RMS_MPS} m/s): {each_way(moving)}.",
              f"Warp's share of the squared error: {np.mean([r.error_share[3] for r in rows]):.2f} as the mean of the "
              f"scenarios' shares, {warp_pooled:.2f} of the whole set's."]
    return "\n".join(lines)


def write_csv(rows: Sequence[ModeSplit], dest: Path) -> None:
    """One row per scenario: the fields of :class:`ModeSplit`, one column per mode or corner."""
    buf = io.StringIO()
    fields = (("error_share", MODES), ("mode_r2", MODES), ("corner_r2", CORNERS), ("corner_r2_without_warp", CORNERS),
              ("corner_r2_warp_only", CORNERS), ("corner_truth_rms", CORNERS), ("squared_error", MODES))
    names = [f"{field}_{part}" for field, parts in fields for part in parts]
    w = csv.writer(buf)
    w.writerow(["scenario", *names])
    for r in rows:
        d = asdict(r)
        w.writerow([r.scenario, *(f"{x:.6g}" for key, _ in fields for x in d[key])])
    with atomic_path(dest) as tmp:
        tmp.write_text(buf.getvalue())


def _main(argv: Sequence[str] | None) -> int:
    from ecu.virtual_sensor import SHIPPED_MODEL
    from rig.sensor.set_eval import VARIANTS

    ap = OneLineArgumentParser(prog="python -m rig.sensor.mode_split", description=__doc__,
                               formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=str(SHIPPED_MODEL),
                    help="model file or folder (default: the ECU's shipped one); 'kalman': the ECU's "
                    "quarter-car filter")
    ap.add_argument("--set", choices=("thesis", "tuning", "held-out"), default="thesis",
                    help="road set (default thesis)")
    ap.add_argument("--variant", choices=VARIANTS, default="nominal", help="car and sensors (default nominal: exact)")
    ap.add_argument("--duration", type=positive_float, default=30.0,
                    help="drive length [s] (default 30; the first 10 s are the lead-in, not scored)")
    ap.add_argument("--true-preview", action="store_true",
                    help="not a sensor: feed the wheelbase preview the true front velocities one wheelbase back "
                    "instead of the model's own estimates, an estimate of what a perfect front estimate would give "
                    "(not a strict bound: the model was trained on a noisy preview); only for a model that reads "
                    "the preview")
    ap.add_argument("--csv", type=Path, default=None, help="also write the rows to this CSV file")
    args = ap.parse_args(argv)
    if args.model != "kalman" and not Path(args.model).exists():
        ap.error(f"--model {args.model}: no such file or folder")
    if args.csv is not None and args.csv.is_dir():
        ap.error(f"--csv {args.csv}: is a folder; give a file name")
    rows = split_set(args.model, args.set, args.variant, args.duration, args.true_preview)
    bound = ", the preview fed the truth (a bound, not a sensor)" if args.true_preview else ""
    print(f"{Path(args.model).name} on the {args.set} set, {args.variant}{bound}:\n")
    print(table(rows))
    if args.csv:
        write_csv(rows, args.csv)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from dbc.errors import DbcError
    from ecu.errors import EcuError
    from plant.errors import PlantError
    from rig.errors import RigError

    return run_cli(_main, argv, (PlantError, DbcError, EcuError, RigError), "python -m rig.sensor.mode_split")


if __name__ == "__main__":
    raise SystemExit(main())
