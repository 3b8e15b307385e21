"""rig evaluate-sensor --set: the variants (noise, payload, tyre) change the drive, and the filter baseline scores."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from rig.sensor.set_eval import KALMAN, evaluate_on_set


def test_variants_drive_another_car_or_other_sensors() -> None:
    rows = evaluate_on_set(KALMAN, "thesis", duration_s=14.0, variants=("nominal", "noise", "payload", "tyre"))
    assert len(rows) == 4 * 12 * 4 and not any(r.in_sample for r in rows)  # the filter trained on nothing
    by = {v: np.array([r.rmse for r in rows if r.variant == v]) for v in ("nominal", "noise", "payload", "tyre")}
    for v in ("noise", "payload", "tyre"):
        assert not np.allclose(by[v], by["nominal"], rtol=1e-6)
    r2 = np.array([r.r2 for r in rows if r.variant == "nominal"])
    assert np.median(r2) > 0.5  # the quarter-car filter is a real estimate (0.75 median on the thesis set)


def test_the_csv_has_a_variant_column(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "rig", "evaluate-sensor", "--models", KALMAN, "--set", "thesis",
                           "--variants", "noise", "--duration", "13", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    head = (tmp_path / "sensor_metrics.csv").read_text().splitlines()
    assert head[0] == "model,set,scenario,corner,rmse,r2,in_sample,variant"
    assert all(line.endswith(",noise") for line in head[1:]) and len(head) == 1 + 48
    assert "thesis set, noise" in (tmp_path / "sensor_metrics.md").read_text()
