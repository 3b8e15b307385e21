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


def test_passive_equivalent_is_the_semi_active_damper_held_at_its_current() -> None:
    """The fair reference equals a constant-current run exactly, and it is the same hardware as every law."""
    from plant.roads.registry import make_road, road_length_for
    from plant.scenario import Scenario
    from plant.simulator import Simulator
    from rig.comfort.runs import LEAD_S, WINDOW_S, passive_equivalent

    ref = passive_equivalent()
    assert ref.constant_current_a == pytest.approx(0.815, abs=0.002)
    res = simulate(ref, "cleats", 20.0)
    length = road_length_for(20.0, LEAD_S + WINDOW_S)
    direct = Simulator(make_road("cleats", length_m=length),
                       Scenario(speed_kmh=20.0, duration_s=LEAD_S + WINDOW_S, damper_mode="semi-active",
                                initial_current_a=ref.constant_current_a)).run()
    for name in res.names:
        np.testing.assert_array_equal(res[name], direct[name])
    assert np.all(res["damper_current_fl"] == ref.constant_current_a)


def test_rows_carry_the_set_limits_and_the_change_against_passive_equivalent() -> None:
    from rig.comfort.runs import passive_equivalent
    from rig.comfort.sets import EvalScenario

    sc = [EvalScenario("iso8608-D:seed=104", 40.0, "tuning")]
    rows = evaluate_matrix([System("passive", plant_passive=True), passive_equivalent(),
                            System("soft", constant_current_a=0.3)], simulate, scenarios=sc)
    assert [r.scenario_set for r in rows] == ["tuning"] * 3
    pe = rows[1]
    # on a rough random road at 40 km/h the body modes are excited: the softest damper is worse, not better,
    # and pays in travel and road holding
    assert pe.rms_change_pe_pct == 0.0 and rows[2].rms_change_pe_pct > 5.0
    assert rows[2].peak_compression_m > pe.peak_compression_m and rows[2].tyre_liftoffs > pe.tyre_liftoffs
    assert all(r.tyre_liftoffs >= 0 and r.peak_compression_m > 0 for r in rows)
