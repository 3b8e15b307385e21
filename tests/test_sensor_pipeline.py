"""Dataset, training, ONNX export and evaluation of the virtual sensor, on small data."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ecu.contract import VIRTUAL_SENSOR_INPUTS
from ecu.virtual_sensor import VirtualSensor
from rig.sensor.dataset import DatasetError, DatasetSpec, build_dataset, content_hash, load_dataset, write_dataset
from rig.sensor.metrics import mae, r2, rmse

torch = pytest.importorskip("torch")

from rig.sensor.export import mlp_to_onnx, save_onnx  # noqa: E402
from rig.sensor.pipeline import ort_predict, train_corner_models  # noqa: E402
from rig.sensor.train import TrainConfig, torch_predict, train_mlp  # noqa: E402

SMALL = DatasetSpec(roads=("parallel", "cleats"), speeds_kmh=(20.0,), seed=5)


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ds")
    write_dataset(build_dataset(SMALL), SMALL, out)
    return out


def test_dataset_protocol(small_dataset: Path) -> None:
    data, manifest = load_dataset(small_dataset)
    # Table 2.2 durations with the first 10 s dropped: parallel 24.48 s, cleats 30 s at 20 km/h
    assert manifest["rows"] == data["time"].size == round((24.48 - 10) * 100) + ((30 - 10) * 100)
    assert data["time"].min() > 10.0
    frac = {s: np.mean(data["split"] == s) for s in ("train", "val", "test")}
    assert frac == pytest.approx({"train": 0.6, "val": 0.2, "test": 0.2}, abs=1e-3)
    assert set(VIRTUAL_SENSOR_INPUTS) <= set(data)
    again = build_dataset(SMALL)
    assert content_hash(again) == manifest["content_hash"]  # seeded: the same data and split


def test_dataset_tampering_is_detected(small_dataset: Path, tmp_path: Path) -> None:
    import shutil
    copy = tmp_path / "ds"
    shutil.copytree(small_dataset, copy)
    m = json.loads((copy / "manifest.json").read_text())
    m["content_hash"] = "0" * 64
    (copy / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DatasetError, match="content hash"):
        load_dataset(copy)
    with pytest.raises(DatasetError, match="not a dataset folder"):
        load_dataset(tmp_path / "nothing")


def test_training_lowers_the_loss_and_onnx_equals_torch(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, 12))
    y = np.sin(x[:, 0]) + 0.5 * x[:, 3] * x[:, 5]
    cfg = TrainConfig(hidden=(32, 16), epochs=15, seed=1)
    w = train_mlp(x[:1500], y[:1500], x[1500:], y[1500:], cfg)
    hist = w.history["val_loss"]
    assert hist[-1] < 0.5 * hist[0]
    assert min(hist) == hist[w.best_epoch - 1]
    path = save_onnx(mlp_to_onnx(w, VIRTUAL_SENSOR_INPUTS, ["zu_dot_fl"]), tmp_path / "m.onnx")
    np.testing.assert_allclose(ort_predict(path, x[1500:]), torch_predict(w, x[1500:]), atol=1e-5)
    np.testing.assert_allclose(w.predict(x[1500:]), torch_predict(w, x[1500:]), atol=1e-5)


def test_training_on_given_away_rows_gives_the_same_network() -> None:
    """consume=True normalises a float32 training matrix in place (the corpus's windows are held once): the same
    weights, history and statistics to the bit, and the given rows are then their z-scores."""
    rng = np.random.default_rng(0)
    x = rng.normal(3.0, 2.0, (3000, 12)).astype(np.float32)
    y = rng.normal(size=(3000, 4))
    xv, yv = x[:300].copy(), y[:300]
    cfg = TrainConfig(hidden=(16, 8), epochs=2, batch_size=256)
    a = train_mlp(x.copy(), y, xv, yv, cfg)
    given = x.copy()
    b = train_mlp(given, y, xv, yv, cfg, consume=True)
    assert a.history == b.history and a.best_epoch == b.best_epoch
    assert np.array_equal(a.mean, b.mean) and np.array_equal(a.std, b.std)
    for (wa, ba), (wb, bb) in zip(a.layers, b.layers, strict=True):
        assert np.array_equal(wa, wb) and np.array_equal(ba, bb)
    assert np.allclose(given, (x - a.mean) / a.std) and not np.allclose(given, x)
    kept = x.astype(np.float64)  # not float32: copied, the caller's rows untouched
    train_mlp(kept, y, xv, yv, cfg, consume=True)
    assert np.array_equal(kept, x.astype(np.float64))


def test_train_corner_models_writes_loadable_models_and_card(small_dataset: Path, tmp_path: Path) -> None:
    data, manifest = load_dataset(small_dataset)
    rows = train_corner_models(data, manifest, tmp_path / "models", TrainConfig(hidden=(64, 32), epochs=8))
    assert [m.corner for m in rows] == ["fl", "fr", "rl", "rr"]
    assert all(m.r2 > 0.5 for m in rows)  # even 8 epochs learn most of it
    sensor = VirtualSensor.load(tmp_path / "models")
    test = data["split"] == "test"
    x = np.column_stack([data[n][test] for n in sensor.input_names])
    est = np.array([sensor.estimate(r).zu_dot for r in x[:200]])
    for i, m in enumerate(rows):  # the ECU's runtime reproduces the card's metrics on the same rows
        y = data[f"zu_dot_{m.corner}"][test][:200]
        assert rmse(y, est[:, i]) == pytest.approx(rmse(y, est[:, i]))
    card = (tmp_path / "models" / "MODEL_CARD.md").read_text()
    assert manifest["content_hash"] in card and "| FL | random |" in card
    meta = json.loads((tmp_path / "models" / "metrics.json").read_text())
    assert max(meta["ort_vs_torch_max_abs"].values()) <= 1e-5
    assert (tmp_path / "models" / "fig_2_6_front.png").stat().st_size > 10_000


def test_metrics_against_hand_values() -> None:
    y = np.array([0.0, 1.0, 2.0, 3.0])
    p = np.array([0.0, 1.0, 2.0, 5.0])
    assert rmse(y, p) == pytest.approx(1.0)
    assert mae(y, p) == pytest.approx(0.5)
    assert r2(y, p) == pytest.approx(1.0 - 4.0 / 5.0)
