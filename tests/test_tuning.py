"""`rig tune` on dask.distributed: results saved per run, and a rerun resumes instead of repeating."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from rig.comfort.tuning import Setting, summarize, tune


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_tune_saves_resumes_and_summarizes(tmp_path: Path) -> None:
    settings = [Setting(1.0, 1000.0, 6000.0), Setting(0.5, 1000.0, 6000.0)]
    rows = tune(settings, tmp_path, roads=("cleats",), speeds=(20.0,), workers=2)
    assert len(rows) == 2
    runs = tmp_path / "tune_runs.csv"
    first = _rows(runs)
    # drop one finished run, as if interrupted: the rerun does only that one
    with runs.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(first[0]))
        w.writeheader()
        w.writerow(first[0])
    calls = []
    rows = tune(settings, tmp_path, roads=("cleats",), speeds=(20.0,), workers=1,
                progress=lambda n, total: calls.append(total))
    assert calls == [1]
    assert len(rows) == 2
    again = {(r["alpha"], r["az_rms"]) for r in rows}
    assert again == {(r["alpha"], r["az_rms"]) for r in first}  # deterministic: same numbers on rerun
    per, glob = summarize(rows)
    best = min(first, key=lambda r: float(r["rms_change_pct"]))
    assert per[0]["alpha"] == float(best["alpha"]) and glob["mean_change_pct"] == pytest.approx(
        float(best["rms_change_pct"]))
