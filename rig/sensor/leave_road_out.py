"""Sensors trained without one road: the thesis set's comfort without an in-sample run.

Why: the shipped sensor was trained on the four thesis roads, so every closed-loop figure on the
thesis set is in-sample. ``rig train --leave-one-road-out --out DIR`` trains, for each road of the
dataset, the thesis's four per-corner networks on the other roads only (all their speeds) and
writes them to ``DIR/without-<road>/``; their metadata list the scenarios they saw.
``rig evaluate-comfort --set thesis --leave-one-road-out DIR`` then drives each road with the
sensor that never saw it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from rig.comfort.plots import file_slug
from rig.errors import RigError
from rig.sensor.train import TrainConfig

LEFT_OUT = "left_out_road.txt"


class LeaveRoadOutError(RigError, ValueError):
    """A leave-one-road-out folder without the model a road needs (one line for the user)."""


def without_road(data: dict[str, np.ndarray], manifest: dict, road: str) -> tuple[dict[str, np.ndarray], dict]:
    """The dataset without the scenarios on ``road`` (and a manifest listing only the rest)."""
    from rig.sensor.provenance import road_realisation

    gone = road_realisation(road)
    keep_ids = [s["id"] for s in manifest["scenarios"] if road_realisation(s["road"]) != gone]
    if len(keep_ids) == len(manifest["scenarios"]):
        raise LeaveRoadOutError(f"the dataset has no scenario on road '{road}'")
    mask = np.isin(data["scenario"], keep_ids)
    sub = {k: v[mask] for k, v in data.items()}
    return sub, {**manifest, "scenarios": [s for s in manifest["scenarios"] if s["id"] in keep_ids]}


def train_leave_one_road_out(data: dict[str, np.ndarray], manifest: dict, out_dir: str | Path,
                             cfg: TrainConfig | None = None,
                             on_road: Callable[[str], None] | None = None) -> list[Path]:
    """For each road of the dataset, the four corner networks trained without it."""
    from rig.sensor.pipeline import train_corner_models

    out = []
    for road in dict.fromkeys(s["road"] for s in manifest["scenarios"]):
        if on_road:
            on_road(road)
        sub, sub_manifest = without_road(data, manifest, road)
        folder = Path(out_dir) / f"without-{file_slug(road)}"
        train_corner_models(sub, sub_manifest, folder, cfg)
        (folder / LEFT_OUT).write_text(road + "\n")  # which road, as its spec (a slug can be ambiguous)
        out.append(folder)
    return out


def model_without(folder: str | Path, road: str) -> Path:
    """The model trained without ``road`` in a leave-one-road-out folder."""
    from rig.sensor.provenance import road_realisation

    target = road_realisation(road)
    for sub in sorted(Path(folder).glob("without-*")):
        left_out = sub / LEFT_OUT
        if left_out.is_file() and road_realisation(left_out.read_text().strip()) == target:
            return sub
    raise LeaveRoadOutError(f"{folder}: no model trained without road '{road}'; make them with 'rig train --data "
                            f"DATA --leave-one-road-out --out {folder}'")
