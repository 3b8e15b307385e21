"""The comfort evaluation: deterministic, the thesis's layout, and the report that gathers it."""

from __future__ import annotations

from dataclasses import astuple
from pathlib import Path

import numpy as np
import pytest

from rig.comfort.evaluate import evaluate_matrix, score, systems_table, thesis_tables
from rig.comfort.runs import System, default_systems, simulate
from rig.report.page import build_report, markdown_to_html


def test_evaluation_is_deterministic_and_passive_is_the_reference() -> None:
    systems = [System("passive", plant_passive=True), System("proposed", "skyhook-linear")]
    a = evaluate_matrix(systems, simulate, roads=("parallel",), speeds=(10.0,))
    b = evaluate_matrix(systems, simulate, roads=("parallel",), speeds=(10.0,))
    assert [astuple(r) for r in a] == [astuple(r) for r in b]
    assert a[0].system == "passive" and a[0].rms_change_pct == 0.0
    assert a[1].rms_change_pct == pytest.approx(100.0 * (a[1].az_rms / a[0].az_rms - 1.0), rel=1e-12)
    md = thesis_tables(a)
    assert "### Parallel corrugations" in md and "| 10 |" in md and "-5.6" in md  # the thesis's figure beside
    assert "| proposed |" in systems_table(a)


def test_score_uses_the_20_s_window_after_the_lead() -> None:
    res = simulate(System("passive", plant_passive=True), "cleats", 25.0)
    row = score(res, "cleats", 25.0, "passive", None)
    w = res["az_cog"][res["time"] > 10.0 + 1e-6]
    assert w.size == 2000
    assert row.az_rms == float(np.sqrt(np.mean(w**2)))
    assert row.az_min == float(w.min()) and row.az_max == float(w.max())
    assert 0.0 < row.tyre_load_rms_rel < 1.0 and row.travel_peak_m > row.travel_rms_m > 0.0


def test_default_systems_cover_every_law() -> None:
    from ecu.controllers import controller_names
    names = {s.controller for s in default_systems() if not s.plant_passive}
    assert names == set(controller_names()) - {"passive"}


def test_report_is_self_contained_html(tmp_path: Path) -> None:
    (tmp_path / "sec").mkdir()
    (tmp_path / "sec" / "t.md").write_text("### Title\n\n| a | b |\n|---|---|\n| 1 | `x` |\n\n- item\n")
    from plant.sim_plot import plot_run
    run = simulate(System("passive", plant_passive=True), "parallel", 10.0, duration_s=2.0)
    plot_run(run, tmp_path / "sec" / "f.png")
    page = build_report([("Section", tmp_path / "sec"), ("Missing", None)], tmp_path / "r.html", "Report")
    text = page.read_text()
    assert "<table><tr><th>a</th><th>b</th></tr><tr><td>1</td><td><code>x</code></td></tr></table>" in text
    assert "data:image/png;base64," in text and "<li>item</li>" in text and "Missing" not in text
    assert markdown_to_html("plain <b>") == "<p>plain &lt;b&gt;</p>"
