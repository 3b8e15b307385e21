"""The semi-active bound and the set protocol: the preview LQ design, its clipping to the damper, and on a
real scenario: no controller within the limits beats the bound, rows are marked in-sample where tuned on,
and headline.json has exactly its keys."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.vehicle_params import VehicleParams
from rig.comfort.preview_lqr import PreviewWeights, _continuous, _zoh, clip_to_damper, preview_gain


def test_preview_regulator_is_stable_and_softens_as_force_costs_more() -> None:
    vp = VehicleParams()
    gains = []
    for force in (1e-7, 1e-5, 1e-3):
        K, n_prev = preview_gain(vp, PreviewWeights(force_per_n2=force, preview_s=0.1), 0.01)
        assert n_prev == 10 and K.shape == (4, 14 + 4 * 11)
        A, Bu, _, _ = _continuous(vp)
        Ad, Bd = _zoh(A, Bu, 0.01)
        closed = Ad - Bd @ K[:, :14]  # the state part of the loop (road preview is an input)
        assert np.max(np.abs(np.linalg.eigvals(closed))) < 1.0
        gains.append(np.linalg.norm(K))
    assert gains[0] > gains[1] > gains[2]


def test_zoh_matches_the_matrix_exponential_of_a_scalar_system() -> None:
    Ad, Bd = _zoh(np.array([[-2.0]]), np.array([[3.0]]), 0.1)
    assert Ad[0, 0] == pytest.approx(math.exp(-0.2))
    assert Bd[0, 0] == pytest.approx(3.0 * (1 - math.exp(-0.2)) / 2.0)


def test_clipping_gives_the_nearest_dissipative_coefficient() -> None:
    soft, hard = np.full(4, 1000.0), np.full(4, 6000.0)
    v = np.array([0.1, 0.1, -0.1, 0.5])  # compression velocities [m/s]; knee at 0.25 m/s, slope 0.6 above
    force = np.array([300.0, -300.0, -10000.0, 1000.0])
    coef = clip_to_damper(force, v, soft, hard, 0.25, 0.6)
    assert coef[0] == pytest.approx(3000.0)  # 300 N at 0.1 m/s
    assert coef[1] == 1000.0  # the damper cannot push against the motion: softest
    assert coef[2] == 6000.0  # more than the hardest end gives
    assert coef[3] == pytest.approx(2500.0)  # above the knee: g(0.5) = 0.25 + 0.6 * 0.25 = 0.4 m/s; 1000 / 0.4


def _tuned(tuned_on: frozenset) -> object:
    from rig.comfort.tuned import Tuned

    laws = {"skyhook-linear": {"comfort": {"params": {"alpha": 0.2, "d_min": 1000.0, "d_max": 3000.0},
                                           "aw_change_pct_mean": -20.0, "meets_limits": True},
                               "balanced": {"params": {"alpha": 0.5, "d_min": 2000.0, "d_max": 4000.0},
                                            "aw_change_pct_mean": -8.0, "meets_limits": True}},
            "groundhook": {"comfort": {"params": {"d_min": 1000.0, "d_max": 6000.0}, "aw_change_pct_mean": 5.0,
                                       "meets_limits": False},
                           "balanced": {"params": {"d_min": 1000.0, "d_max": 6000.0}, "aw_change_pct_mean": 2.0,
                                        "meets_limits": True}}}
    return Tuned(laws, {"comfort": 0.6, "balanced": VehicleParams().passive_equivalent_current_a}, tuned_on, "tuning")


@pytest.fixture(scope="module")
def one_scenario():
    from rig.comfort.bound import WEIGHT_GRID
    from rig.comfort.protocol import evaluate_scenario
    from rig.comfort.sets import EvalScenario
    from rig.sensor.provenance import road_realisation

    sc = EvalScenario("iso8608-C:seed=202", 50.0, "held-out")
    tuned = _tuned(frozenset({(road_realisation(sc.road), 50.0)}))  # as if tuned on this very scenario
    return evaluate_scenario(sc, tuned, preview_grid=(WEIGHT_GRID[1], WEIGHT_GRID[4])), tuned


def test_no_controller_within_the_limits_beats_the_bound(one_scenario) -> None:
    from rig.comfort.limits import MODES, violations

    res, _ = one_scenario
    pe = next(r for r in res.rows if r.system == "passive-equivalent")
    assert pe.aw_change_pe_pct == 0.0
    for mode in MODES:
        bound = next(r for r in res.rows if r.system == "bound" and r.mode == mode)
        assert bound.source
        for r in res.rows:
            if r.system not in ("passive", "bound") and not violations(r, pe, mode):
                assert r.a_w >= bound.a_w, (r.system, r.mode)
        assert not violations(bound, pe, mode)
    # the balanced best-constant is the passive-equivalent current: the same run, the same numbers
    bc = next(r for r in res.rows if r.system == "best-constant" and r.mode == "balanced")
    assert bc.a_w == pe.a_w and bc.tyre_load_rms_rel == pe.tyre_load_rms_rel


def test_rows_tuned_on_the_scenario_are_in_sample_and_references_are_not(one_scenario) -> None:
    res, _ = one_scenario
    flags = {(r.system, r.mode): r.in_sample for r in res.rows}
    assert flags[("passive", "all")] is False and flags[("passive-equivalent", "all")] is False
    assert flags[("constant-0.3A", "all")] is False
    for mode in ("comfort", "balanced"):  # the bound is a run of the scenario: in-sample exactly when that run is
        bound = next(r for r in res.rows if r.system == "bound" and r.mode == mode)
        if bound.source.startswith("preview"):  # the preview controller: no sensor, no tuned setting
            assert bound.in_sample is False
        else:
            name, _, rest = bound.source.partition(" (")
            src_mode = rest.removesuffix(" mode)") if rest else "all"
            source = next(r for r in res.rows if r.system == name and r.mode == src_mode)
            assert source.a_w == bound.a_w and bound.in_sample is source.in_sample
    assert flags[("skyhook-linear", "comfort")] is True and flags[("groundhook", "balanced")] is True
    assert flags[("best-constant", "comfort")] is True  # the constant was chosen on the tuning set too


def test_headline_has_exactly_its_keys_and_counts_in_sample_runs(one_scenario) -> None:
    from rig.comfort.headline import KEYS, MODE_KEYS, headline, headline_text

    res, tuned = one_scenario
    laws = {m: tuned.proposed_law(m) for m in ("comfort", "balanced")}
    assert laws == {"comfort": "skyhook-linear", "balanced": "skyhook-linear"}
    doc = headline(res.rows, "held-out", laws)
    assert tuple(doc) == KEYS and doc["reference"] == "passive-equivalent" and doc["scenarios"] == 1
    assert doc["in_sample_runs"] == sum(r.in_sample for r in res.rows) > 0
    for mode, m in doc["modes"].items():
        assert tuple(m) == MODE_KEYS
        pro = next(r for r in res.rows if r.system == "skyhook-linear" and r.mode == mode)
        assert m["aw_change_pct_mean"] == pytest.approx(pro.aw_change_pe_pct)
        bound = next(r for r in res.rows if r.system == "bound" and r.mode == mode)
        assert m["bound_aw_change_pct_mean"] == pytest.approx(bound.aw_change_pe_pct)
        if bound.aw_change_pe_pct < 0:
            assert m["fraction_of_bound_gain"] == pytest.approx(pro.aw_change_pe_pct / bound.aw_change_pe_pct)
        oracle = next(r for r in res.rows if r.system == "oracle-skyhook-linear" and r.mode == mode)
        assert m["oracle_gap_pct_max"] == pytest.approx(100 * (pro.a_w / oracle.a_w - 1))
    assert "comfort mode" in headline_text(doc) and "sensor errors" not in headline_text(doc)
    assert doc["sensor_errors"] == "exact" and doc["law_bias_time_s"] == 0.0
    assert "DC blocker at 2 s" in headline_text(headline(res.rows, "held-out", laws, 2.0))
    from dataclasses import replace

    noisy = [replace(r, sensor_errors="production") for r in res.rows]
    doc = headline(noisy, "held-out", laws)
    assert doc["sensor_errors"] == "production" and "**production** sensor errors" in headline_text(doc)
    with pytest.raises(ValueError, match="one sensor-error profile"):
        headline([*res.rows, noisy[0]], "held-out", laws)


def test_thesis_tables_get_best_constant_and_the_bound_per_mode() -> None:
    from rig.comfort.bound import WEIGHT_GRID
    from rig.comfort.evaluate import evaluate_matrix, systems_table
    from rig.comfort.limits import violations
    from rig.comfort.runs import System, passive_equivalent, simulate
    from rig.comfort.thesis_refs import add_references
    from rig.comfort.tuned import load_tuned

    pe_runs = {}

    def keep(road, speed, system, res):
        if system == "passive-equivalent":
            pe_runs[(road, speed)] = res

    systems = [System("passive", plant_passive=True), passive_equivalent(), System("proposed", "skyhook-linear")]
    rows = evaluate_matrix(systems, simulate, ("cleats",), (20.0,), keep=keep)
    rows = add_references(rows, pe_runs, load_tuned(), grid=WEIGHT_GRID[:1])
    pe = next(r for r in rows if r.system == "passive-equivalent")
    for mode in ("comfort", "balanced"):
        bc = next(r for r in rows if r.system == "best-constant" and r.mode == mode)
        assert bc.a_w == pe.a_w  # the tuned best constant is the passive-equivalent current: the same run
        bound = next(r for r in rows if r.system == "bound" and r.mode == mode)
        assert all(r.a_w >= bound.a_w for r in rows if r.system not in ("passive", "bound")
                   and not violations(r, pe, mode))
    table = systems_table(rows)
    assert "| bound (comfort mode) |" in table and "| best-constant (balanced mode) |" in table


def test_every_system_gets_its_share_of_the_bounds_gain(one_scenario) -> None:
    from rig.comfort.set_tables import mode_table

    res, _ = one_scenario
    bound = next(r for r in res.rows if r.system == "bound" and r.mode == "comfort")
    pro = next(r for r in res.rows if r.system == "skyhook-linear" and r.mode == "comfort")
    table = mode_table(res.rows, "comfort", "skyhook-linear")
    assert "share of the bound's gain" in table
    assert f"| {round(100 * pro.aw_change_pe_pct / bound.aw_change_pe_pct):d} % |" in table.split("(proposed)")[1]
    assert "| bound | " in table and "| 100 % |" in table.split("| bound | ")[1]


def test_a_law_drawn_on_an_earlier_laws_point_says_so_in_the_legend() -> None:
    from rig.comfort.set_tables import legend_labels

    pts = {"skyhook-linear": (0.982, 0.913), "skyhook-2state": (0.982, 0.913), "add": (0.999, 0.992),
           "hybrid": (0.982 + 1e-12, 0.913), "groundhook": None, "mixed-sh-add": (0.982, 0.9131)}
    assert legend_labels(pts) == {
        "skyhook-linear": "skyhook-linear", "skyhook-2state": "skyhook-2state (= skyhook-linear)", "add": "add",
        "hybrid": "hybrid (= skyhook-linear)", "groundhook": "groundhook", "mixed-sh-add": "mixed-sh-add"}
