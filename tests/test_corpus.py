"""The scenario corpus: seeded draws, bit-for-bit determinism, resume after a stop, what each file holds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from plant.roads.iso8608 import DEFAULT_SEED
from plant.sim_result import read_parquet
from rig.corpus.build import CorpusError, CorpusOptions, build_corpus, read_manifest
from rig.corpus.distribution import draw_scenario
from rig.corpus.runner import COMMAND_COLUMNS, run_draw

LAWS = ("skyhook-2state", "skyhook-linear", "groundhook")
DURATION_S = 3.0


def test_draws_are_seeded_per_index_and_never_a_thesis_road():
    a = [draw_scenario(7, i, 20.0, LAWS) for i in range(300)]
    assert a == [draw_scenario(7, i, 20.0, LAWS) for i in range(300)]
    assert a[5] == draw_scenario(7, 5, 20.0, LAWS)  # scenario i does not depend on how many there are
    assert a != [draw_scenario(8, i, 20.0, LAWS) for i in range(300)]
    assert all(f"seed={DEFAULT_SEED}" not in d.road for d in a)
    assert all(d.road.split(":")[0] not in ("parallel", "angled") and ":" in d.road for d in a)
    speeds = np.array([d.speed_kmh for d in a])
    assert speeds.min() >= 5.0 and speeds.max() <= 100.0 and speeds.std() > 20
    kinds = {d.policy for d in a}
    assert kinds == {"passive", "constant", "random", "law"}
    assert {d.law for d in a if d.policy == "law"} == set(LAWS)
    assert {d.steer for d in a} == {"straight", "lane-change", "sine", "circle"}
    for d in a:
        if d.steer == "circle":  # lateral acceleration within 5 m/s^2
            assert (d.speed_kmh / 3.6) ** 2 / d.steer_params["circle_radius_m"] <= 5.0 + 1e-9


@pytest.mark.parametrize("policy", ["passive", "constant", "random", "law"])
def test_each_policy_records_its_commands(policy: str):
    draw = next(d for d in (draw_scenario(3, i, DURATION_S, LAWS) for i in range(200)) if d.policy == policy)
    res = run_draw(draw)
    cmd = np.column_stack([res[c] for c in COMMAND_COLUMNS])
    assert cmd.shape == (300, 4)
    if policy == "passive":
        assert np.all(np.isnan(cmd))
    else:
        assert np.all((cmd >= 0.3 - 1e-9) & (cmd <= 1.6 + 1e-9))
        applied = np.column_stack([res[f"damper_current_{c}"] for c in ("fl", "fr", "rl", "rr")])
        lagged = cmd[:-1] - applied[1:]  # the valve follows the command of the period before (10 ms lag)
        assert np.corrcoef(cmd[:-1].ravel(), applied[1:].ravel())[0, 1] > 0.8 if policy != "constant" \
            else np.abs(lagged).max() < 1e-6
    if policy == "constant":
        assert np.all(cmd == draw.current_a)
    if policy == "random":
        assert len(np.unique(cmd[:, 0])) > 1
    assert res.metadata["corpus"]["index"] == draw.index


def test_corpus_is_deterministic_resumable_and_guards_its_folder(tmp_path: Path):
    a, b = tmp_path / "a", tmp_path / "b"
    stops = iter([False, True])
    first = build_corpus(CorpusOptions(a, 4, seed=11, duration_s=DURATION_S), should_stop=lambda: next(stops, True))
    assert len(first["scenarios"]) == 2  # stopped after the second finished scenario: both on disk and listed
    assert all((a / s["file"]).is_file() for s in first["scenarios"])
    kept = {s["file"]: (a / s["file"]).stat().st_mtime_ns for s in first["scenarios"]}
    full = build_corpus(CorpusOptions(a, 4, seed=11, duration_s=DURATION_S))
    assert [s["index"] for s in full["scenarios"]] == [0, 1, 2, 3]
    assert all((a / f).stat().st_mtime_ns == t for f, t in kept.items())  # not run again
    other = build_corpus(CorpusOptions(b, 4, seed=11, duration_s=DURATION_S))
    assert [s["content_hash"] for s in other["scenarios"]] == [s["content_hash"] for s in full["scenarios"]]
    for s in full["scenarios"]:
        assert (a / s["file"]).read_bytes() == (b / s["file"]).read_bytes()  # bit for bit
        res = read_parquet(a / s["file"])
        assert len(res) == s["rows"] == 300 and res.metadata["corpus"]["road"] == s["spec"]["road"]
    assert read_manifest(a)["seed"] == 11 and json.loads((a / "manifest.json").read_text())["version"] == 1
    with pytest.raises(CorpusError, match=r"holds another corpus \(seed 11, asked for 12\)"):
        build_corpus(CorpusOptions(a, 4, seed=12, duration_s=DURATION_S))


SHIPPED = Path(__file__).resolve().parents[1] / "ecu" / "models" / "hybrid-preview" / "hybrid-preview.onnx"


def test_a_law_draw_with_a_sensor_runs_on_its_estimates_and_only_law_draws_change():
    draws = [draw_scenario(3, i, DURATION_S, LAWS) for i in range(200)]
    law = next(d for d in draws if d.policy == "law" and d.law.startswith("skyhook"))
    oracle, sensed = run_draw(law), run_draw(law, str(SHIPPED))
    cmd_o = np.column_stack([oracle[c] for c in COMMAND_COLUMNS])
    cmd_s = np.column_stack([sensed[c] for c in COMMAND_COLUMNS])
    assert np.all((cmd_s >= 0.3 - 1e-9) & (cmd_s <= 1.6 + 1e-9))
    assert np.abs(cmd_s - cmd_o).max() > 0.05  # the law followed the estimates, not the truth
    assert sensed.metadata["sensor_in_loop"] == SHIPPED.name and "sensor_in_loop" not in oracle.metadata
    other = next(d for d in draws if d.policy == "random")
    a, b = run_draw(other), run_draw(other, str(SHIPPED))
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a.columns) and "sensor_in_loop" not in b.metadata


def test_a_sensor_corpus_records_its_model_and_refuses_another(tmp_path: Path):
    first = build_corpus(CorpusOptions(tmp_path, 1, seed=11, duration_s=DURATION_S, sensor=SHIPPED))
    assert first["sensor"]["file"] == SHIPPED.name and len(first["sensor"]["sha256"]) == 64
    assert read_manifest(tmp_path)["sensor"] == first["sensor"]
    with pytest.raises(CorpusError, match=r"sensor hybrid-preview\.onnx \(SHA-256 [0-9a-f]{12}\), asked for the "
                       r"oracle\); .*--sensor"):
        build_corpus(CorpusOptions(tmp_path, 2, seed=11, duration_s=DURATION_S))  # the oracle would mix in
    # the model's folder is the same model as its ONNX file: the corpus goes on
    more = build_corpus(CorpusOptions(tmp_path, 2, seed=11, duration_s=DURATION_S, sensor=SHIPPED.parent))
    assert len(more["scenarios"]) == 2 and more["sensor"] == first["sensor"]
    assert build_corpus(CorpusOptions(tmp_path / "o", 1, seed=11, duration_s=DURATION_S))["sensor"] is None


def test_distribution_2_draws_smoother_roads_and_drawn_paving_and_leaves_version_1_alone():
    from plant.roads.registry import make_road
    from rig.corpus.distribution import VERSION

    assert VERSION == 1 and draw_scenario(0, 2, 20.0, LAWS) == draw_scenario(0, 2, 20.0, LAWS, 1)
    assert draw_scenario(0, 2, 20.0, LAWS).road == "iso8608-B:seed=616130500"  # the shipped sensor's corpus
    a = [draw_scenario(0, i, 20.0, LAWS, 2) for i in range(400)]
    assert a == [draw_scenario(0, i, 20.0, LAWS, 2) for i in range(400)]
    families = [d.road.split(":")[0] for d in a]
    assert set(families) == {"iso8608", "waves", "bump", "pothole", "corrugations", "cleats", "fatigue", "mixed"}
    assert all(f"seed={DEFAULT_SEED}" not in d.road for d in a)

    def value(road: str, key: str) -> float:
        return float(dict(kv.split("=") for kv in road.split(":")[1].split(","))[key])

    gd = np.array([value(d.road, "gd_n0_m3") for d in a if d.road.startswith("iso8608:")])
    assert gd.min() >= 4e-6 and gd.max() <= 1.024e-3 and (gd < 32e-6).sum() >= 10  # smooth roads: below class B
    paving = [d.road for d in a if d.road.startswith("fatigue:")]
    lengths = np.array([value(r, "block_length_m") for r in paving])
    assert len(paving) >= 20 and lengths.min() >= 0.08 and lengths.max() <= 0.30 and np.ptp(lengths) > 0.15
    heights = np.array([value(r, "block_amplitude_m") for r in paving])
    assert heights.min() >= 0.002 and heights.max() <= 0.015
    waves = np.array([value(d.road, "amplitude_m") for d in a if d.road.startswith("waves:")])
    assert waves.min() >= 0.002 and waves.max() <= 0.03 and (waves < 0.005).any()
    for d in a[:40]:  # every drawn spec is a road the plant builds
        make_road(d.road, length_m=60.0)
    with pytest.raises(ValueError, match="unknown corpus distribution 3"):
        draw_scenario(0, 0, 20.0, LAWS, 3)


def test_a_corpus_of_distribution_2_records_it_and_a_resume_needs_it(tmp_path: Path):
    built = build_corpus(CorpusOptions(tmp_path, 1, seed=11, duration_s=DURATION_S, distribution=2))
    assert built["version"] == 2 and read_manifest(tmp_path)["version"] == 2
    assert built["scenarios"][0]["spec"]["road"] == draw_scenario(11, 0, DURATION_S, LAWS, 2).road
    with pytest.raises(CorpusError, match=r"version 2, asked for 1.*--distribution"):
        build_corpus(CorpusOptions(tmp_path, 2, seed=11, duration_s=DURATION_S))
