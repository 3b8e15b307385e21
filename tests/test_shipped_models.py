"""The models shipped in ecu/models/ load in the ECU and re-evaluate to their card's metrics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ecu.virtual_sensor import VirtualSensor
from rig.dataset import DatasetSpec, build_dataset, content_hash
from rig.sensor_eval import evaluate_on_dataset

SHIPPED = Path(__file__).resolve().parent.parent / "ecu" / "models" / "thesis-mlp"


@pytest.fixture(scope="module")
def thesis_dataset() -> dict:
    return build_dataset(DatasetSpec())


def test_shipped_models_were_trained_on_todays_plant(thesis_dataset: dict) -> None:
    card = json.loads((SHIPPED / "metrics.json").read_text())
    # if the plant changes, this fails: retrain with `rig dataset` + `rig train` and ship the new models
    assert content_hash(thesis_dataset) == card["dataset"]["content_hash"]


def test_shipped_models_reproduce_their_card(thesis_dataset: dict) -> None:
    card = {m["corner"]: m for m in json.loads((SHIPPED / "metrics.json").read_text())["metrics"]}
    rows = evaluate_on_dataset(VirtualSensor.load(SHIPPED), thesis_dataset)
    for m in rows:
        ref = card[m.corner]
        assert m.test_rmse == pytest.approx(ref["test_rmse"], abs=1e-4)
        assert m.val_rmse == pytest.approx(ref["val_rmse"], abs=1e-4)
        assert m.r2 == pytest.approx(ref["r2"], abs=1e-4)
        assert m.mae == pytest.approx(ref["mae"], abs=1e-4)
