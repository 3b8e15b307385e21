"""rig evaluate-sensor --set: the variants (noise, payload, tyre) change the drive, and the filter baseline scores."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rig.sensor.set_eval import KALMAN, evaluate_on_set


def test_variants_drive_another_car_or_other_sensors() -> None:
    rows = evaluate_on_set(KALMAN, "thesis", duration_s=14.0, variants=("nominal", "noise", "payload", "tyre"))
    assert len(rows) == 4 * 12 * 4 and not any(r.in_sample for r in rows)  # the filter trained on nothing
    by = {v: np.array([r.rmse for r in rows if r.variant == v]) for v in ("nominal", "noise", "payload", "tyre")}
    for v in ("noise", "payload", "tyre"):
        assert not np.allclose(by[v], by["nominal"], rtol=1e-6)
    r2 = np.array([r.r2 for r in rows if r.variant == "nominal"])
    assert np.median(r2) > 0.5  # the quarter-car filter is a real estimate (0.75 median on the thesis set)
    assert all(0.05 < r.truth_rms < 1.0 for r in rows)  # every thesis corner moves (about 0.3 m/s RMS)


def test_a_corner_that_hardly_moves_is_named_in_the_summary() -> None:
    from rig.sensor.set_eval import MOVING_RMS_MPS, SetSensorRow, set_summary

    rows = [SetSensorRow("m", "held-out", "s", c, 0.03, r2, False, "nominal", rms)
            for c, r2, rms in (("fl", -300.0, 0.002), ("fr", 0.8, 0.3), ("rl", 0.9, 0.3), ("rr", 0.7, 0.3))]
    line = set_summary(rows)
    assert "R^2 mean -74.400" in line  # the mean over every corner, as defined
    assert f"over the 3 corners that move (true RMS >= {MOVING_RMS_MPS} m/s): R^2 mean 0.800, worst 0.700" in line


def test_the_csv_has_a_variant_column(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "rig", "evaluate-sensor", "--models", KALMAN, "--set", "thesis",
                           "--variants", "noise", "--duration", "13", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    head = (tmp_path / "sensor_metrics.csv").read_text().splitlines()
    assert head[0] == "model,set,scenario,corner,rmse,r2,in_sample,variant,truth_rms"
    assert all(line.split(",")[-2] == "noise" for line in head[1:]) and len(head) == 1 + 48
    assert "thesis set, noise" in (tmp_path / "sensor_metrics.md").read_text()
    table = subprocess.run([sys.executable, "-m", "rig.sensor.set_tables", str(tmp_path / "sensor_metrics.csv")],
                           capture_output=True, text=True, timeout=60)
    assert table.returncode == 0, table.stderr
    row = table.stdout.splitlines()[2].split(" | ")
    r2 = [float(line.split(",")[5]) for line in head[1:]]
    assert row[:3] == ["| kalman", "thesis", "noise"] and float(row[4]) == round(sum(r2) / len(r2), 3)


def test_in_loop_rows_score_the_estimates_the_ecu_computed_under_the_law() -> None:
    from ecu.virtual_sensor import MODELS_DIR
    from rig.sensor.in_loop import estimates_in_loop, in_loop_on_set, tuned_laws

    laws = tuned_laws("comfort")
    assert set(laws) >= {"skyhook-linear", "groundhook"}
    rows = in_loop_on_set(MODELS_DIR / "thesis-mlp", "thesis", {"skyhook-linear": laws["skyhook-linear"]}, 13.0,
                          variants=("nominal", "noise"))
    assert len(rows) == 96 and [r.variant for r in rows[::48]] == ["in-loop skyhook-linear",
                                                                   "in-loop skyhook-linear noise"]
    assert all(r.in_sample for r in rows)  # the thesis network was trained on these roads
    exact, noisy = (np.array([r.r2 for r in rows[i:i + 48]]) for i in (0, 48))
    assert np.isfinite(noisy).all() and not np.array_equal(exact, noisy)
    t, est, truth = estimates_in_loop(MODELS_DIR / "thesis-mlp", "skyhook-linear", laws["skyhook-linear"],
                                      "cleats", 20.0, 13.0)
    k = t >= 10.0
    assert np.isfinite(est[k][:-1]).all() and np.corrcoef(est[k][:-1, 0], truth[k][:-1, 0])[0, 1] > 0.8
    # the noise variant's drive of scenario k (cleats at 20 km/h is the thesis set's 7th) is its row's drive
    from plant.sensor_profiles import sensor_profile
    from rig.sensor.set_eval import NOISE_SEED

    _, est_n, truth_n = estimates_in_loop(MODELS_DIR / "thesis-mlp", "skyhook-linear", laws["skyhook-linear"],
                                          "cleats", 20.0, 13.0, sensor_profile("production", NOISE_SEED + 7))
    row = next(r for r in rows[48:] if r.scenario == "cleats@20" and r.corner == "fl")
    ok = k & np.isfinite(est_n[:, 0])
    assert row.r2 == pytest.approx(1 - np.sum((truth_n[ok, 0] - est_n[ok, 0]) ** 2)
                                   / np.sum((truth_n[ok, 0] - truth_n[ok, 0].mean()) ** 2), abs=1e-9)
    assert not np.allclose(est_n[ok], est[ok])  # the ECU read other signals


def test_in_loop_laws_come_from_the_tuned_folder_given(tmp_path: Path) -> None:
    """rig evaluate-sensor --in-loop --tuned DIR: the settings of a folder rig tune wrote, not the shipped ones."""
    import json
    import shutil

    from rig.comfort.tuned import SHIPPED_TUNED
    from rig.sensor.in_loop import tuned_laws

    shutil.copy(SHIPPED_TUNED / "best_constant.json", tmp_path)
    doc = json.loads((SHIPPED_TUNED / "tuned_laws.json").read_text())
    doc["laws"]["skyhook-linear"]["comfort"]["params"] = {"alpha": 0.25, "d_min": 1111.0, "d_max": 4444.0}
    (tmp_path / "tuned_laws.json").write_text(json.dumps(doc))
    mine, shipped = tuned_laws("comfort", tmp_path), tuned_laws("comfort")
    assert (mine["skyhook-linear"]["alpha"], mine["skyhook-linear"]["d_min"], mine["skyhook-linear"]["d_max"]) == (
        0.25, 1111.0, 4444.0)
    assert mine["skyhook-linear"] != shipped["skyhook-linear"] and mine["groundhook"] == shipped["groundhook"]


def test_set_tables_answers_help_and_names_a_missing_file(tmp_path: Path, capsys) -> None:
    from rig.sensor.set_tables import main

    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0 and "sensor_metrics.csv" in capsys.readouterr().out
    assert main([str(tmp_path / "none.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "none.csv: not found" in err
