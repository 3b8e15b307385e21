"""The models shipped in ecu/models/ load in the ECU and re-evaluate to their card's metrics."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ecu.virtual_sensor import VirtualSensor
from rig.sensor.dataset import DatasetSpec, build_dataset, content_hash
from rig.sensor.evaluate import evaluate_on_dataset

SHIPPED = Path(__file__).resolve().parent.parent / "ecu" / "models" / "thesis-mlp"


@pytest.fixture(scope="module")
def thesis_dataset() -> dict:
    return build_dataset(DatasetSpec())


def test_shipped_models_were_trained_on_todays_plant(thesis_dataset: dict) -> None:
    """Today's thesis dataset is the card's: the same protocol, the same rows, and (the next test) the same
    metrics to 1e-4. Its content hash is not compared: another build of numpy, scipy or numba changes the
    last bits of a few samples (seen: d6dc5e6d... when trained, 687c1a16... with numpy 2.4, numba 0.68),
    which says nothing about the plant. If the plant changes, the metrics move: retrain and ship."""
    from dataclasses import asdict

    card = json.loads((SHIPPED / "metrics.json").read_text())
    assert card["dataset"]["spec"] == json.loads(json.dumps(asdict(DatasetSpec())))
    assert thesis_dataset["time"].size == card["dataset"]["rows"]
    assert len(content_hash(thesis_dataset)) == 64


def test_shipped_models_reproduce_their_card(thesis_dataset: dict) -> None:
    card = {m["corner"]: m for m in json.loads((SHIPPED / "metrics.json").read_text())["metrics"]}
    rows = evaluate_on_dataset(VirtualSensor.load(SHIPPED), thesis_dataset)
    for m in rows:
        ref = card[m.corner]
        assert m.test_rmse == pytest.approx(ref["test_rmse"], abs=1e-4)
        assert m.val_rmse == pytest.approx(ref["val_rmse"], abs=1e-4)
        assert m.r2 == pytest.approx(ref["r2"], abs=1e-4)
        assert m.mae == pytest.approx(ref["mae"], abs=1e-4)


def test_past_the_thesis_models_load_in_the_ecu(thesis_dataset: dict) -> None:
    import numpy as np

    from rig.sensor.models import windowed
    from rig.sensor.pipeline import ort_predict

    models = SHIPPED.parent
    mlp4 = VirtualSensor.load(models / "mlp4" / "mlp4.onnx")
    tdnn4 = VirtualSensor.load(models / "tdnn4" / "tdnn4.onnx")
    assert mlp4.window == 1 and tdnn4.window == 10
    x, ends = windowed(thesis_dataset, tdnn4.input_names, 10)
    test = thesis_dataset["split"][ends] == "test"
    est = ort_predict(models / "tdnn4" / "tdnn4.onnx", x[test])
    y = np.column_stack([thesis_dataset[f"zu_dot_{c}"][ends][test] for c in ("fl", "fr", "rl", "rr")])
    rmse = np.sqrt(np.mean((est - y) ** 2, axis=0))
    assert np.all(rmse < 0.06)  # its card: 0.042-0.048 m/s on the random split
