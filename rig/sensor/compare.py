"""Every virtual-sensor model on both splits: the thesis network, the four-output and the
temporal network, and the Kalman-filter baseline; the issue's goals checked on the result."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from dbc.vocabulary import CORNERS
from rig.sensor import kalman as kalman
from rig.sensor.metrics import mae, r2, rmse
from rig.sensor.models import MODELS, export, train_by_scenario, train_random_split, write_card
from rig.sensor.provenance import metadata_entries
from rig.sensor.studies import StudyRow, leave_one_scenario_out
from rig.sensor.train import TrainConfig


def kalman_rows(data: dict[str, np.ndarray], model_error: float = 0.0, name: str = "kalman") -> list[StudyRow]:
    """Random split: road noise chosen on the validation rows, scored on the test rows.
    By scenario: chosen on the other 11 scenarios, scored on the one left out.
    The filter runs once per candidate noise level; every choice reads from those runs.
    ``model_error``: the filter's masses, stiffnesses and damping off by that fraction."""
    rows = []
    scen = [int(s) for s in np.unique(data["scenario"])]
    truth = np.column_stack([data[f"zu_dot_{c}"] for c in CORNERS])
    runs = {q: kalman.estimate(data, q, model_error=model_error) for q in kalman.ROAD_NOISE_GRID}
    val, test = data["split"] == "val", data["split"] == "test"
    q = min(runs, key=lambda k: rmse(truth[val], runs[k][val]))
    est = runs[q]
    for i, c in enumerate(CORNERS):
        y = truth[:, i]
        rows.append(StudyRow("random split", name, c, rmse(y[val], est[val, i]), rmse(y[test], est[test, i]),
                             r2(y[test], est[test, i]), mae(y[test], est[test, i])))
    for sid in scen:
        held = data["scenario"] == sid
        q = min(runs, key=lambda k: rmse(truth[~held], runs[k][~held]))
        est = runs[q]
        for i, c in enumerate(CORNERS):
            y = truth[held, i]
            rows.append(StudyRow(f"scenario {sid}", name, c, float("nan"), rmse(y, est[held, i]),
                                 r2(y, est[held, i]), mae(y, est[held, i])))
    return rows


def compare(data: dict[str, np.ndarray], manifest: dict, models_out: Path | None, cfg: TrainConfig | None = None,
            thesis_by_scenario: Sequence[StudyRow] | None = None,
            progress: Callable[[str], None] | None = None) -> list[StudyRow]:
    rows: list[StudyRow] = []
    for spec in MODELS.values():
        w, r = train_random_split(data, spec, cfg)
        r += train_by_scenario(data, spec, cfg, progress)
        rows += r
        if models_out is not None:
            (models_out / spec.name).mkdir(parents=True, exist_ok=True)
            export(w, spec, models_out / spec.name, {"dataset_hash": manifest.get("content_hash", ""),
                                                     "split": "random",
                                                     **metadata_entries(manifest.get("scenarios", []), manifest)})
            write_card(models_out / spec.name, spec, r, manifest.get("content_hash", ""))
    if thesis_by_scenario is None:
        thesis_by_scenario = leave_one_scenario_out(data, cfg=cfg, progress=progress)
    rows += [StudyRow(r.variant if r.variant.startswith("scenario") else r.table, "thesis-mlp", r.corner,
                      r.val_rmse, r.test_rmse, r.r2, r.mae) for r in thesis_by_scenario]
    rows += kalman_rows(data)
    return rows


def summary(rows: Sequence[StudyRow], thesis_random: Sequence[StudyRow]) -> str:
    """Mean test RMSE per model and split (corners and held-out scenarios averaged), and the goals."""
    all_rows = [*rows, *[StudyRow("random split", "thesis-mlp", r.corner, r.val_rmse, r.test_rmse, r.r2, r.mae)
                         for r in thesis_random]]
    models = ("thesis-mlp", "mlp4", "tdnn4", "kalman")
    lines = ["### Virtual sensors on both splits (mean test RMSE over corners [m/s]; mean R^2)", "",
             "| model | random split RMSE | random R^2 | by scenario RMSE | by scenario R^2 |", "|---|---|---|---|---|"]
    means = {}
    for m in models:
        rnd = [r for r in all_rows if r.variant == m and r.table == "random split"]
        scn = [r for r in all_rows if r.variant == m and r.table.startswith("scenario")]
        if not rnd or not scn:
            continue
        means[m] = float(np.mean([r.test_rmse for r in scn]))
        lines.append(f"| {m} | {np.mean([r.test_rmse for r in rnd]):.4f} | {np.mean([r.r2 for r in rnd]):.3f} | "
                     f"{means[m]:.4f} | {np.mean([r.r2 for r in scn]):.3f} |")
    if "thesis-mlp" in means:
        best = min((m for m in means if m not in ("thesis-mlp", "kalman")), key=means.get, default=None)
        rnd_thesis = [r.r2 for r in thesis_random]
        lines += ["", f"- thesis network, random split: R^2 >= 0.95 on every corner: "
                      f"{'yes' if min(rnd_thesis) >= 0.95 else 'no'} (min {min(rnd_thesis):.3f})"]
        if best:
            gain = 1.0 - means[best] / means["thesis-mlp"]
            lines.append(f"- best model by scenario: {best}, mean RMSE {100 * gain:.1f} % below the thesis network "
                         f"(goal: 30 %), {'below' if means[best] < means.get('kalman', np.inf) else 'not below'} "
                         f"the Kalman filter")
    return "\n".join(lines) + "\n"
