"""A virtual sensor trained on a corpus: the evaluation roads excluded, noise on, provenance and domain in the file."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rig.corpus.build import CorpusOptions, build_corpus

torch = pytest.importorskip("torch")


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("corpus")
    build_corpus(CorpusOptions(out, 5, seed=3, duration_s=4.0, workers=1))
    return out


def test_evaluation_roads_are_excluded_and_noise_is_per_run(corpus: Path, tmp_path: Path) -> None:
    from rig.sensor.corpus_data import load_corpus

    fake = tmp_path / "c"
    shutil.copytree(corpus, fake)
    manifest = json.loads((fake / "manifest.json").read_text())
    done = [s for s in manifest["scenarios"] if s.get("file")]
    done[0]["spec"]["road"] = "cleats"  # a thesis road
    done[1]["spec"]["road"] = "mixed:seed=206"  # a held-out road
    (fake / "manifest.json").write_text(json.dumps(manifest))
    names = ("accel_z", "command_current_fl", "kf_zu_dot_fl")
    noisy = load_corpus(fake, names)
    assert sorted(noisy.excluded) == ["cleats", "mixed:seed=206"] and len(noisy.scenarios) == len(done) - 2
    clean = load_corpus(fake, names, noise=False)
    diff = noisy.columns["accel_z"] - clean.columns["accel_z"]
    assert 0.005 < np.std(diff) < 0.03  # the production profile's 0.01 m/s^2 plus a bias per run
    np.testing.assert_array_equal(noisy.columns["zu_dot_fl"], clean.columns["zu_dot_fl"])  # the truth stays exact
    assert np.all(np.isfinite(noisy.columns["command_current_fl"]))  # the passive car counts as PE current


def test_an_exact_share_of_the_scenarios_keeps_exact_signals(corpus: Path) -> None:
    from rig.sensor.corpus_data import CorpusDataError, exact_scenario, load_corpus

    names = ("accel_z",)
    clean, noisy = load_corpus(corpus, names, noise=False), load_corpus(corpus, names)
    assert load_corpus(corpus, names, exact_share=1.0).columns["accel_z"].tolist() == clean.columns["accel_z"].tolist()
    assert load_corpus(corpus, names, exact_share=0.0).columns["accel_z"].tolist() == noisy.columns["accel_z"].tolist()
    half = load_corpus(corpus, names, exact_share=0.5)
    exact = {s["index"] for s in half.scenarios if s["exact_signals"]}
    assert exact == {s["index"] for s in half.scenarios if exact_scenario(s["index"], 0.5)}
    for s in half.scenarios:  # each scenario exact or noisy as drawn, the others untouched
        rows = half.columns["scenario"] == s["index"]
        want = (clean if s["index"] in exact else noisy).columns["accel_z"][rows]
        np.testing.assert_array_equal(half.columns["accel_z"][rows], want)
    draws = [exact_scenario(i, 0.3) for i in range(2000)]  # a draw per scenario, at the share asked for
    assert 0.26 < np.mean(draws) < 0.34
    with pytest.raises(CorpusDataError, match="share"):
        load_corpus(corpus, names, exact_share=1.5)


def test_rig_train_on_a_corpus_writes_a_model_the_ecu_runs(corpus: Path, tmp_path: Path) -> None:
    from ecu.domain_guard import TrainingDomain
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.provenance import training_set

    out = tmp_path / "m"
    done = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--model", "hybrid",
                           "--epochs", "1", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "validation RMSE" in done.stdout and (out / "MODEL_CARD.md").is_file()
    sensor = VirtualSensor.load(out / "hybrid.onnx")
    assert sensor.window == 10 and "command_current_fl" in sensor.input_names and "kf_zu_dot_rr" in sensor.input_names
    seen = training_set(out / "hybrid.onnx")
    assert seen.roads and not seen.covers("cleats") and not seen.covers("mixed:seed=206")
    dom = TrainingDomain.from_metadata(sensor.metadata)
    assert dom.speed_mps is not None and 0 < dom.speed_mps[0] < dom.speed_mps[1] and "accel_z" in dom.quantiles
    listing = subprocess.run([sys.executable, "-m", "ecu", "inputs", "--model", str(out / "hybrid.onnx")],
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0 and "command_current_fl" in listing.stdout
    assert "computed by the ECU" in listing.stdout


def test_rig_train_corpus_takes_the_history_and_layer_sizes_it_is_given(corpus: Path, tmp_path: Path) -> None:
    """``--window`` and ``--hidden`` reach a corpus family (``--hidden`` was once ignored there); a gru refuses
    ``--hidden`` in one line, as it refuses ``--window``."""
    from ecu.virtual_sensor import VirtualSensor

    out = tmp_path / "m"
    done = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--model", "hybrid",
                           "--epochs", "1", "--window", "3", "--hidden", "16,8", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    sensor = VirtualSensor.load(out / "hybrid.onnx")
    width = len(sensor.input_names)
    assert sensor.window == 3 and json.loads(sensor.metadata["architecture"]) == [3 * width, 16, 8, 4]
    assert "hidden layers [16, 8]" in (out / "MODEL_CARD.md").read_text()
    gru = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--model", "gru",
                          "--hidden", "16", "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
    assert gru.returncode == 2 and "--hidden" in gru.stderr and "Traceback" not in gru.stderr
    assert len(gru.stderr.strip().splitlines()) == 1 and not (tmp_path / "g").exists()


def test_rig_train_corpus_takes_the_loss_stride_and_schedule_it_is_given_and_refuses_them_where_they_mean_nothing(
        corpus: Path, tmp_path: Path) -> None:
    from ecu.virtual_sensor import VirtualSensor

    out, full = tmp_path / "m", tmp_path / "full"
    given = ["--stride", "3", "--lr-drop-every", "2"]
    runs = [subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--model", "hybrid",
                            "--epochs", "1", "--loss", "relative", *extra, "--out", str(o)],
                           capture_output=True, text=True, timeout=600) for o, extra in ((out, given), (full, []))]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr + runs[1].stderr
    done = runs[0]
    assert "validation loss" in done.stderr and "(relative)" in done.stderr  # not an RMSE in m/s
    assert "rig train: loading " in done.stderr and "measuring the guard's agreement limit" in done.stderr  # no silence
    meta = VirtualSensor.load(out / "hybrid.onnx").metadata
    assert meta["loss"].startswith("relative") and meta["training_stride"] == "3"
    full_meta = VirtualSensor.load(full / "hybrid.onnx").metadata
    assert full_meta["training_stride"] == "1"
    assert "every 2 epochs, 1 epochs" in meta["training_schedule"]
    assert "every 3 epochs" in full_meta["training_schedule"]  # the shipped file's schedule by default
    card, card_full = ((o / "MODEL_CARD.md").read_text() for o in (out, full))
    assert "Loss: relative" in card and "one in 3 of each scenario" in card and "one in" not in card_full
    windows = [int(re.search(r"\((\d+) windows", c).group(1)) for c in (card, card_full)]
    assert abs(windows[0] * 3 - windows[1]) <= 3 * 2 * len(json.loads(meta["training_scenarios"]))  # a third
    assert "Schedule: Adam 0.003 x0.5 every 2 epochs" in card
    for flag, value in (("--loss", "mse"), ("--stride", "2"), ("--lr-drop-every", "2"), ("--exact-share", "0.5")):
        for extra in (["--corpus", str(corpus), "--model", "gru"], ["--data", str(tmp_path / "none")]):
            bad = subprocess.run([sys.executable, "-m", "rig", "train", *extra, flag, value,
                                  "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
            assert bad.returncode == 2 and flag in bad.stderr and "Traceback" not in bad.stderr
            assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "g").exists()
    for extra in (["--exact-share", "1.5"], ["--exact-share", "0.5", "--no-noise"]):
        bad = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), *extra,
                              "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and "--exact-share" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_the_preview_family_trains_on_the_corpus_and_names_its_fed_back_inputs(corpus: Path, tmp_path: Path) -> None:
    from ecu.virtual_sensor import VirtualSensor
    from ecu.wheelbase_preview import PREVIEW_INPUTS
    from rig.sensor.corpus_train import train_corpus_model
    from rig.sensor.train import TrainConfig

    done = train_corpus_model(corpus, "hybrid-preview", tmp_path, TrainConfig(epochs=1, batch_size=256))
    sensor = VirtualSensor.load(done.path)
    assert sensor.input_names[-2:] == PREVIEW_INPUTS and "kf_zu_dot_fl" in sensor.input_names
    domain = json.loads(sensor.metadata["training_domain"])
    assert "preview_zu_dot_rl" not in domain["input_quantiles"]
    assert domain["agreement_abs_limit_mps"] >= 0.3  # measured on its validation scenarios, never below the default
    assert sensor.metadata["training_preview_noise"] == "scaled"  # the family's default, as the shipped file
    listing = subprocess.run([sys.executable, "-m", "ecu", "inputs", "--model", str(done.path)],
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0 and "one wheelbase ago" in listing.stdout


def test_the_damped_family_reads_the_scheduled_filter_and_the_ecu_runs_it(corpus: Path, tmp_path: Path) -> None:
    from ecu.derived_inputs import KF_DAMPED_INPUTS
    from ecu.virtual_sensor import VirtualSensor

    out = tmp_path / "m"
    done = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--epochs", "1",
                           "--model", "hybrid-damped", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    sensor = VirtualSensor.load(out / "hybrid-damped.onnx")
    assert set(KF_DAMPED_INPUTS) <= set(sensor.input_names) and "kf_zu_dot_fl" in sensor.input_names
    assert json.loads(sensor.metadata["residual_of"]) == [f"kf_zu_dot_{c}" for c in ("fl", "fr", "rl", "rr")]
    listing = subprocess.run([sys.executable, "-m", "ecu", "inputs", "--model", str(out / "hybrid-damped.onnx")],
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0 and "the damping the ECU commanded" in listing.stdout


def test_rig_train_takes_the_preview_noise_for_the_preview_family_only(corpus: Path, tmp_path: Path) -> None:
    from ecu.virtual_sensor import VirtualSensor

    out = tmp_path / "m"
    done = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--epochs", "1",
                           "--preview-noise", "fixed", "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    sensor = VirtualSensor.load(out / "hybrid-ripple.onnx")  # the default family, the shipped sensor's
    assert sensor.metadata["training_preview_noise"] == "fixed"
    assert {f"wheel_speed_ripple_{c}" for c in ("fl", "fr", "rl", "rr")} <= set(sensor.input_names)
    assert "Preview training noise: fixed" in (out / "MODEL_CARD.md").read_text()
    for extra in (["--corpus", str(corpus), "--model", "hybrid"], ["--data", str(tmp_path / "none")]):
        bad = subprocess.run([sys.executable, "-m", "rig", "train", *extra, "--preview-noise", "scaled",
                              "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and "--preview-noise" in bad.stderr and "Traceback" not in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "g").exists()


def test_rig_train_keeps_the_filter_setting_it_trained_with_in_the_model(corpus: Path, tmp_path: Path) -> None:
    from ecu.derived_inputs import FILTER_ACCEL_STD_KEY, KF_INPUTS
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.corpus_data import load_corpus

    names = ("accel_z", "roll_rate", "pitch_rate", *KF_INPUTS)
    default, wary = load_corpus(corpus, names), load_corpus(corpus, names, filter_accel_std_mps2=1.2)
    assert default.columns["accel_z"].tolist() == wary.columns["accel_z"].tolist()  # the same noisy channels
    assert np.abs(default.columns["kf_zu_dot_rl"] - wary.columns["kf_zu_dot_rl"]).max() > 1e-3  # another filter
    assert (default.filter_accel_std_mps2, wary.filter_accel_std_mps2) == (0.3, 1.2)
    out = tmp_path / "m"
    done = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--epochs", "1",
                           "--model", "hybrid", "--filter-accel-std", "1.2", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert VirtualSensor.load(out / "hybrid.onnx").metadata[FILTER_ACCEL_STD_KEY] == "1.2"
    assert "assumes 1.2 m/s^2 of noise" in (out / "MODEL_CARD.md").read_text()
    listing = subprocess.run([sys.executable, "-m", "ecu", "inputs", "--model", str(out / "hybrid.onnx")],
                             capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0 and "filter assumes 1.2 m/s^2" in listing.stdout
    for extra in (["--corpus", str(corpus), "--model", "tdnn-c"], ["--corpus", str(corpus), "--model", "gru"],
                  ["--data", str(tmp_path / "none")]):
        bad = subprocess.run([sys.executable, "-m", "rig", "train", *extra, "--filter-accel-std", "1.2",
                              "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and "--filter-accel-std" in bad.stderr and "Traceback" not in bad.stderr
        assert len(bad.stderr.strip().splitlines()) == 1 and not (tmp_path / "g").exists()
    for value in ("0", "inf", "nan"):
        bad = subprocess.run([sys.executable, "-m", "rig", "train", "--corpus", str(corpus), "--filter-accel-std",
                              value, "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and "positive, finite" in bad.stderr and "Traceback" not in bad.stderr
        assert not (tmp_path / "g").exists()


def test_a_recurrent_sensor_carries_its_state_through_the_graph(corpus: Path, tmp_path: Path) -> None:
    from ecu.derived_inputs import KF_INPUTS
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.corpus_data import load_corpus
    from rig.sensor.recurrent import GRU_INPUTS, GruConfig, gru_reference, train_gru_model

    path, w, _ = train_gru_model(corpus, tmp_path, GruConfig(epochs=1, hidden=8, chunk=50, burn_in=10))
    cols = load_corpus(corpus, GRU_INPUTS, limit=1).columns
    x = np.column_stack([cols[n] for n in GRU_INPUTS])[:200]
    ref = gru_reference(w, x, np.column_stack([cols[n] for n in KF_INPUTS])[:200])
    sensor = VirtualSensor.load(path)
    assert sensor.state_size == 8 and sensor.window == 1
    got = np.array([sensor.estimate(row).zu_dot for row in x])
    np.testing.assert_allclose(got, ref, atol=1e-5)  # float32 graph against the float64 step
    sensor.reset()  # back to a zero state: the same run gives the same estimates
    np.testing.assert_allclose(np.array([sensor.estimate(row).zu_dot for row in x[:20]]), got[:20], atol=1e-7)
    first = sensor.estimate(x[0]).zu_dot  # without a reset the state carries on: another answer
    assert not np.allclose(first, got[0], atol=1e-7)


@pytest.fixture(scope="module")
def one_epoch_model(corpus: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    from rig.sensor.corpus_train import train_corpus_model
    from rig.sensor.train import TrainConfig

    out = tmp_path_factory.mktemp("m")
    return train_corpus_model(corpus, "hybrid-preview", out, TrainConfig(epochs=1, batch_size=256)).path


def test_an_ensemble_measures_its_own_agreement_limit_on_the_corpus(corpus: Path, one_epoch_model: Path,
                                                                    tmp_path: Path) -> None:
    """The mean of a model with itself is that model, so the limit measured on the same validation scenarios
    must be the member's own; the output file appears only with its limit in it."""
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.ensemble import write_ensemble

    out = tmp_path / "ens.onnx"
    limit = write_ensemble([one_epoch_model, one_epoch_model], out, corpus=corpus, seed=0)
    own = json.loads(VirtualSensor.load(one_epoch_model).metadata["training_domain"])["agreement_abs_limit_mps"]
    dom = json.loads(VirtualSensor.load(out).metadata["training_domain"])
    assert limit == pytest.approx(own, abs=1e-4) and dom["agreement_abs_limit_mps"] == pytest.approx(own, abs=1e-4)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ens.onnx"]  # no temporary file left beside it


def test_an_ensembles_limit_comes_from_scenarios_no_member_saw(corpus: Path, one_epoch_model: Path,
                                                               tmp_path: Path, capsys) -> None:
    """Two trainings on one corpus have each seen the other's validation tenth: refused there. On a corpus
    neither saw every scenario counts, and the limit is the one measured on all of them."""
    import onnx

    from rig.errors import RigError
    from rig.sensor.corpus_data import split_by_scenario
    from rig.sensor.ensemble import main, unseen_scenarios, write_ensemble
    from rig.sensor.guard_limit import corpus_ids, limit_from_excess, validation_excess

    model = one_epoch_model
    fresh = tmp_path / "fresh"
    build_corpus(CorpusOptions(fresh, 3, seed=4, duration_s=4.0, workers=1))
    every = corpus_ids(fresh).tolist()
    assert len(every) >= 2
    assert unseen_scenarios([model, model], fresh) == every
    sid = corpus_ids(corpus)
    assert unseen_scenarios([model, model], corpus, seed=0) == np.unique(sid[split_by_scenario(sid, 0)]).tolist()
    twin = onnx.load(str(model))  # another training on the same corpus: the same scenarios, other weights
    next(p for p in twin.metadata_props if p.key == "val_rmse_mps").value = "0.5"
    onnx.save(twin, str(tmp_path / "twin.onnx"))
    with pytest.raises(RigError, match="were all trained on it"):
        unseen_scenarios([model, tmp_path / "twin.onnx"], corpus, seed=0)
    argv = [str(model), str(tmp_path / "twin.onnx"), "--out", str(tmp_path / "e.onnx"), "--corpus", str(corpus)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rig corpus --out NEW" in err and not (tmp_path / "e.onnx").exists()
    limit = write_ensemble([model, tmp_path / "twin.onnx"], tmp_path / "e.onnx", corpus=fresh)
    assert limit == pytest.approx(limit_from_excess(validation_excess(model, fresh, every)), abs=1e-4)
