"""The ensemble of corpus sensors (rig/sensor/ensemble.py): one graph whose output is the members' mean,
its metadata the union of their provenance and the intersection of their domains, run by the ECU."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ecu.virtual_sensor import VirtualSensor
from rig.errors import RigError
from rig.sensor.ensemble import MEMBERS_KEY, ensemble_model, intersect_domains, main, write_ensemble
from rig.sensor.export import mlp_to_onnx, save_onnx
from rig.sensor.train import MlpWeights

INPUTS = ["accel_z", "roll_rate", "pitch_rate", "kf_zu_dot_fl", "kf_zu_dot_fr", "kf_zu_dot_rl", "kf_zu_dot_rr"]
OUTPUTS = ["zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr"]
WINDOW = 2


def _member(path: Path, seed: int, speed: tuple[float, float], quantile: tuple[float, float],
            policies: list[str], scenarios: list[dict], window: int = WINDOW,
            extra: dict[str, str] | None = None) -> Path:
    rng = np.random.default_rng(seed)
    n_in = len(INPUTS) * window
    w = MlpWeights(mean=rng.normal(size=n_in), std=rng.uniform(0.5, 2.0, n_in),
                   layers=((rng.normal(size=(n_in, 8)), rng.normal(size=8)),
                           (rng.normal(size=(8, 4)), rng.normal(size=4))))
    domain = {"speed_mps": list(speed), "input_quantiles": {"accel_z": list(quantile), "roll_rate": [-1.0, 1.0]},
              "policies": policies, "noise_profile": "production", "agreement_abs_limit_mps": 0.5}
    meta = {"window": str(window), "training_domain": json.dumps(domain), "training_scenarios": json.dumps(scenarios),
            "training_families": json.dumps(sorted({s["road"].split(":")[0] for s in scenarios})),
            "training_policies": json.dumps(policies), "val_rmse_mps": "0.09", "model": "hybrid-preview",
            "residual_of": json.dumps(INPUTS[-4:]), **(extra or {})}
    last = [len(INPUTS) * (window - 1) + INPUTS.index(n) for n in INPUTS[-4:]]
    return save_onnx(mlp_to_onnx(w, INPUTS, OUTPUTS, meta, residual_of=last), path)


@pytest.fixture
def members(tmp_path: Path) -> list[Path]:
    a = _member(tmp_path / "a.onnx", 1, (1.0, 30.0), (-5.0, 6.0), ["constant", "law", "passive"],
                [{"road": "waves:length_m=8", "speed_kmh": 20.0}, {"road": "bump:height_m=0.05", "speed_kmh": 30.0}])
    b = _member(tmp_path / "b.onnx", 2, (2.0, 35.0), (-6.0, 4.0), ["law", "passive", "random"],
                [{"road": "bump:height_m=0.05", "speed_kmh": 30.0},
                 {"road": "cleats:height_m=0.03", "speed_kmh": 10.0}])
    return [a, b]


def test_the_output_is_the_mean_of_the_members(members: list[Path], tmp_path: Path) -> None:
    import onnxruntime as ort

    out = tmp_path / "ens.onnx"
    write_ensemble(members, out)
    x = np.random.default_rng(3).normal(size=(16, len(INPUTS) * WINDOW)).astype(np.float32)
    each = [ort.InferenceSession(str(m)).run(None, {"features": x})[0] for m in members]
    got = ort.InferenceSession(str(out)).run(None, {"features": x})[0]
    assert got.shape == (16, 4)
    np.testing.assert_allclose(got, (each[0] + each[1]) / 2, rtol=1e-5, atol=1e-5)
    assert np.abs(each[0] - each[1]).max() > 0.1  # the members differ, so the mean is not either one


def test_the_ecu_runs_it_as_one_sensor(members: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "ens.onnx"
    write_ensemble(members, out)
    sensor = VirtualSensor.load(out)
    assert sensor.metadata["window"] == str(WINDOW)
    assert json.loads(sensor.metadata["input_names"]) == INPUTS


def test_provenance_united_and_domain_intersected(members: list[Path]) -> None:
    meta = {p.key: p.value for p in ensemble_model(members).metadata_props}
    roads = [s["road"] for s in json.loads(meta["training_scenarios"])]
    assert roads == ["waves:length_m=8", "bump:height_m=0.05", "cleats:height_m=0.03"]  # each once
    assert json.loads(meta["training_families"]) == ["bump", "cleats", "waves"]
    dom = json.loads(meta["training_domain"])
    assert dom["speed_mps"] == [2.0, 30.0]
    assert dom["input_quantiles"]["accel_z"] == [-5.0, 4.0]
    assert dom["policies"] == ["law", "passive"]  # only what every member saw
    assert "agreement_abs_limit_mps" not in dom  # the members' limits are theirs, not the mean's
    assert [m["file"] for m in json.loads(meta[MEMBERS_KEY])] == ["a.onnx", "b.onnx"]


def test_domain_intersection_keeps_only_shared_inputs() -> None:
    d = intersect_domains([{"speed_mps": None, "input_quantiles": {"a": [0, 2], "b": [1, 3]}, "policies": ["law"]},
                           {"speed_mps": None, "input_quantiles": {"a": [1, 3]}, "policies": ["law", "passive"]}])
    assert d == {"speed_mps": None, "input_quantiles": {"a": [1, 2]}, "policies": ["law"]}


def test_members_that_read_different_inputs_are_refused(members: list[Path], tmp_path: Path) -> None:
    other = _member(tmp_path / "c.onnx", 4, (1.0, 30.0), (-5.0, 6.0), ["law"], [], window=3)
    with pytest.raises(RigError, match="differ in their metadata 'window'"):
        ensemble_model([members[0], other])
    with pytest.raises(RigError, match="at least two"):
        ensemble_model(members[:1])


def test_members_share_one_quarter_car_filter_and_the_ensemble_names_it(tmp_path: Path) -> None:
    """One input row feeds every member, so their filters (``rig train --filter-accel-std``) must be one."""
    from ecu.derived_inputs import FILTER_ACCEL_STD_KEY

    def member(name: str, seed: int, std: str | None) -> Path:
        return _member(tmp_path / name, seed, (1.0, 30.0), (-5.0, 6.0), ["law"], [],
                       extra={FILTER_ACCEL_STD_KEY: std} if std else None)

    wary = [member("a.onnx", 1, "1.2"), member("b.onnx", 2, "1.2")]
    write_ensemble(wary, tmp_path / "e.onnx")
    assert VirtualSensor.load(tmp_path / "e.onnx").metadata[FILTER_ACCEL_STD_KEY] == "1.2"
    plain = ensemble_model([member("c.onnx", 3, "0.3"), member("d.onnx", 4, None)])  # 0.3 is the default
    assert FILTER_ACCEL_STD_KEY in {p.key for p in plain.metadata_props}
    with pytest.raises(RigError, match="different noise models"):
        ensemble_model([wary[0], tmp_path / "d.onnx"])
    with pytest.raises(RigError, match="must be a positive number"):
        ensemble_model([wary[0], member("f.onnx", 5, "inf")])


def test_the_command_line_says_what_is_wrong_in_one_line(members: list[Path], tmp_path: Path, capsys) -> None:
    assert main([str(members[0]), str(tmp_path / "missing.onnx"), "--out", str(tmp_path / "e.onnx")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "missing.onnx: model file not found" in err
    assert not (tmp_path / "e.onnx").exists()
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    assert main([str(members[0]), str(bad), "--out", str(tmp_path / "e.onnx")]) == 2
    assert "not an ONNX model" in capsys.readouterr().err
    assert main([*map(str, members), "--out", str(tmp_path / "e.onnx")]) == 0
    assert "the mean of 2 models" in capsys.readouterr().out
