"""No in-sample run goes unmarked: models record what they were trained on, evaluations read it, and the
leave-one-road-out sensors make the thesis set's comfort out-of-sample."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from rig.sensor.dataset import DatasetSpec, build_dataset, load_dataset, write_dataset
from rig.sensor.provenance import TrainingSet, road_realisation, training_set

torch = pytest.importorskip("torch")

SMALL = DatasetSpec(roads=("parallel", "cleats"), speeds_kmh=(20.0,), seed=5)


def test_roads_compare_by_realisation_defaults_filled_in() -> None:
    assert road_realisation("fatigue") == road_realisation("fatigue:seed=8608") == road_realisation("FATIGUE")
    assert road_realisation("fatigue:seed=205") != road_realisation("fatigue")
    assert road_realisation("cleats:height_m=0.04,spacing_m=3") != road_realisation("cleats")
    assert TrainingSet(None, None).covers("waves")  # a model that does not say counts as in-sample


def test_shipped_models_say_they_were_trained_on_the_thesis_roads() -> None:
    from ecu.virtual_sensor import MODELS_DIR

    for name in ("thesis-mlp", "mlp4", "tdnn4"):
        seen = training_set(MODELS_DIR / name)
        assert seen.families == {"parallel", "angled", "cleats", "fatigue"}
        assert seen.covers("cleats") and seen.covers("fatigue:seed=8608")
        assert not seen.covers("fatigue:seed=205") and not seen.covers("iso8608-C:seed=202")


@pytest.fixture(scope="module")
def loro(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rig.sensor.leave_road_out import train_leave_one_road_out
    from rig.sensor.train import TrainConfig

    d = tmp_path_factory.mktemp("loro")
    write_dataset(build_dataset(SMALL), SMALL, d / "ds")
    data, manifest = load_dataset(d / "ds")
    train_leave_one_road_out(data, manifest, d / "models", TrainConfig(hidden=(16,), epochs=2, batch_size=256))
    return d


def test_leave_one_road_out_models_list_only_the_other_roads(loro: Path) -> None:
    import onnxruntime as ort

    from rig.sensor.leave_road_out import LeaveRoadOutError, model_without

    without_parallel = model_without(loro / "models", "parallel")
    assert without_parallel.name == "without-parallel"
    meta = ort.InferenceSession(str(without_parallel / "fl.onnx")).get_modelmeta().custom_metadata_map
    assert json.loads(meta["training_scenarios"]) == [{"road": "cleats", "speed_kmh": 20.0}]
    assert json.loads(meta["training_families"]) == ["cleats"]
    assert json.loads(meta["training_policies"]) == ["passive"]  # the thesis dataset: the passive car (the guard)
    seen = training_set(without_parallel)
    assert seen.covers("cleats") and not seen.covers("parallel")
    with pytest.raises(LeaveRoadOutError, match="no model trained without road 'fatigue'"):
        model_without(loro / "models", "fatigue")


def _comfort_rows(out: Path) -> list[dict[str, str]]:
    with (out / "comfort.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def _rig(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rig", *argv], capture_output=True, text=True, timeout=600)


def test_comfort_rows_of_a_sensor_trained_on_the_road_are_marked_in_sample(loro: Path, tmp_path: Path) -> None:
    base = ("evaluate-comfort", "--road", "parallel", "--speed", "20", "--systems", "proposed", "oracle-skyhook")
    seen = _rig(*base, "--out", str(tmp_path / "a"), "--model", str(loro / "models" / "without-cleats"))
    assert seen.returncode == 0, seen.stderr
    rows = _comfort_rows(tmp_path / "a")
    assert {"set", "mode", "reference", "in_sample"} <= set(rows[0]) and rows[0]["set"] == "thesis"
    flags = {r["system"]: r["in_sample"] for r in rows}
    assert flags == {"passive": "False", "passive-equivalent": "False", "proposed": "True",
                     "oracle-skyhook": "False"}  # the oracle uses no sensor
    unseen = _rig(*base, "--out", str(tmp_path / "b"), "--leave-one-road-out", str(loro / "models"))
    assert unseen.returncode == 0, unseen.stderr
    assert {r["system"]: r["in_sample"] for r in _comfort_rows(tmp_path / "b")}["proposed"] == "False"
    assert "in-sample runs 0" in (tmp_path / "b" / "comfort.md").read_text()
    missing = _rig(*base, "--out", str(tmp_path / "c"), "--leave-one-road-out", str(tmp_path))
    assert missing.returncode == 2 and "no model trained without road 'parallel'" in missing.stderr
    assert "Traceback" not in missing.stderr


def test_sensor_metrics_on_a_set_mark_the_rows_in_sample(tmp_path: Path) -> None:
    from ecu.virtual_sensor import THESIS_MODEL
    from rig.sensor.set_eval import evaluate_on_set, write_set_report

    rows = evaluate_on_set(THESIS_MODEL, "thesis", duration_s=14.0)
    assert len(rows) == 12 * 4 and all(r.in_sample for r in rows)
    write_set_report(rows, tmp_path)
    with (tmp_path / "sensor_metrics.csv").open(newline="") as fh:
        head = next(csv.reader(fh))
    assert head == ["model", "set", "scenario", "corner", "rmse", "r2", "in_sample", "variant", "truth_rms"]
    assert all(r.rmse > 0 for r in rows)


def test_a_temporal_model_on_a_road_scores_the_cycles_it_has_an_estimate_for(tmp_path: Path) -> None:
    from ecu.virtual_sensor import MODELS_DIR, VirtualSensor
    from rig.sensor.evaluate import evaluate_on_road

    rows = evaluate_on_road(VirtualSensor.load(MODELS_DIR / "tdnn4" / "tdnn4.onnx"), "cleats", 20.0, 13.0, tmp_path)
    assert len(rows) == 4
    assert all(math.isfinite(r.test_rmse) and math.isfinite(r.r2) and r.r2 > 0.5 for r in rows)
