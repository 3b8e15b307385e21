"""The law search (`rig tune --law NAME --mode M`): a compass search that leaves grid edges, honours the
mode's limits as constraints, and resumes from its run file."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from rig.comfort.law_search import ORACLE_PREFIX, REFERENCE, RunCache, TuningError, _key, oracle_gaps, rank, search
from rig.comfort.sets import EvalScenario

SCEN = (EvalScenario("iso8608-C:seed=1", 30.0, "tuning"), EvalScenario("waves", 50.0, "tuning"))


@dataclass(frozen=True)
class _M:
    a_w: float
    tyre_load_rms_rel: float
    tyre_liftoffs: int
    peak_compression_m: float


class AnalyticRuns:
    """Stands in for the closed loop with known answers: a_w is a bowl with its minimum inside the box at
    alpha 0.3, d_min 2300, d_max 4100 N s/m; tyre-load variation grows as the damper softens."""

    def __init__(self) -> None:
        self.asked: list[tuple] = []

    def ensure(self, jobs) -> None:
        self.asked += [_key(*j) for j in jobs]

    def get(self, law, params, road, speed) -> _M:
        if law == REFERENCE:
            return _M(1.0, 0.10, 10, 0.02)
        a_w = 0.5 + (params["alpha"] - 0.3) ** 2 + ((params["d_min"] - 2300) / 5000) ** 2 \
            + ((params["d_max"] - 4100) / 5000) ** 2
        if law.startswith(ORACLE_PREFIX):  # the true velocities: better, the more so the softer the floor
            a_w /= 1.0 + self.oracle_gap_pct(params) / 100.0
        load = 0.10 * (1.0 + (3000.0 - params["d_min"]) / 4000.0)
        return _M(a_w, load, 10, 0.02)

    @staticmethod
    def oracle_gap_pct(params) -> float:
        """The sensor's cost: 10 % at d_min 1000 N s/m, none from 2500 up."""
        return 10.0 * max(0.0, 2500.0 - params["d_min"]) / 1500.0


def test_search_finds_an_interior_optimum_away_from_every_grid_edge() -> None:
    runs = AnalyticRuns()
    res = search("skyhook-linear", "comfort", SCEN, runs)  # comfort: tyre load up to +25 % (d_min >= 2000)
    assert res.meets_limits and res.at_box_edge == ()
    assert res.params["alpha"] == pytest.approx(0.3, abs=0.07)
    assert res.params["d_min"] == pytest.approx(2300, abs=400)
    assert res.params["d_max"] == pytest.approx(4100, abs=400)
    assert res.aw_change_pct_mean == pytest.approx(100 * (0.5 + (res.params["alpha"] - 0.3) ** 2
                                                         + ((res.params["d_min"] - 2300) / 5000) ** 2
                                                         + ((res.params["d_max"] - 4100) / 5000) ** 2 - 1))


def test_a_finer_search_goes_on_from_where_the_default_one_stops() -> None:
    """--min-step and --max-iterations: more points, nearer the bowl's minimum, never worse."""
    coarse = search("skyhook-linear", "comfort", SCEN, AnalyticRuns())
    fine = search("skyhook-linear", "comfort", SCEN, AnalyticRuns(), min_step=1.0 / 64.0, max_iterations=24)
    assert fine.points_evaluated > coarse.points_evaluated
    assert fine.aw_change_pct_mean <= coarse.aw_change_pct_mean
    assert fine.params["alpha"] == pytest.approx(0.3, abs=0.02)
    assert fine.params["d_min"] == pytest.approx(2300, abs=100)
    assert fine.params["d_max"] == pytest.approx(4100, abs=100)


def test_the_modes_limits_are_constraints_not_penalties_on_comfort() -> None:
    # balanced: tyre load no higher than the reference's, so d_min >= 3000 although comfort wants 2300
    res = search("skyhook-linear", "balanced", SCEN, AnalyticRuns())
    assert res.meets_limits and res.params["d_min"] >= 3000 - 1e-6
    assert res.params["d_min"] == pytest.approx(3000, abs=700)
    comfort_best = {"alpha": 0.3, "d_min": 2300.0, "d_max": 4100.0}
    breaking, _, _ = rank("skyhook-linear", comfort_best, SCEN, AnalyticRuns(), "balanced")
    assert breaking == len(SCEN)  # the comfort optimum breaks the balanced limits on every scenario


def test_the_gap_to_the_oracle_twin_is_a_constraint_when_asked_for() -> None:
    """--max-oracle-gap: the comfort optimum (d_min 2300, gap 1.3 %) breaks a 0.5 % cap, so the search moves
    to a stiffer floor (d_min >= 2425) and records the gap; without the cap no twin is run at all."""
    free_runs, capped_runs = AnalyticRuns(), AnalyticRuns()
    free = search("skyhook-linear", "comfort", SCEN, free_runs)
    capped = search("skyhook-linear", "comfort", SCEN, capped_runs, max_oracle_gap_pct=0.5)
    assert free.oracle_gap_pct_max is None and not any(k[0].startswith(ORACLE_PREFIX) for k in free_runs.asked)
    assert AnalyticRuns.oracle_gap_pct(free.params) > 0.5
    assert capped.meets_limits and capped.params["d_min"] >= 2425 - 1e-6
    assert capped.oracle_gap_pct_max == pytest.approx(AnalyticRuns.oracle_gap_pct(capped.params))
    assert capped.oracle_gap_pct_max <= 0.5
    assert capped.aw_change_pct_mean > free.aw_change_pct_mean  # the constraint costs comfort, as it should
    assert oracle_gaps("skyhook-linear", free.params, SCEN, AnalyticRuns()) == pytest.approx(
        [AnalyticRuns.oracle_gap_pct(free.params)] * len(SCEN))
    breaking, _, _ = rank("skyhook-linear", free.params, SCEN, AnalyticRuns(), "comfort", max_oracle_gap_pct=0.5)
    assert breaking == len(SCEN)


def test_an_unknown_law_is_refused() -> None:
    with pytest.raises(ValueError, match="cannot be tuned"):
        search("passive", "comfort", SCEN, AnalyticRuns())


def test_run_file_is_written_per_run_and_a_rerun_resumes(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from rig.dist.cluster import dask_client

    soft = {"d_min": 1000.0, "d_max": 6000.0}
    jobs = [(REFERENCE, {}, "cleats", 20.0), ("groundhook", soft, "cleats", 20.0),
            (ORACLE_PREFIX + "groundhook", soft, "cleats", 20.0)]
    path = tmp_path / "tune_runs.csv"
    with dask_client(None, 1) as client:
        RunCache(path, client).ensure(jobs)
        with path.open(newline="") as fh:
            first = list(csv.DictReader(fh))
        assert [r["law"] for r in sorted(first, key=lambda r: r["law"])] == ["groundhook", "oracle-groundhook",
                                                                              REFERENCE]
        calls = []
        again = RunCache(path, client, progress=lambda n, total: calls.append(total))
        again.ensure(jobs)
        assert calls == []  # nothing rerun
        g = again.get("groundhook", {"d_max": 6000.0, "d_min": 1000.0}, "cleats", 20.0)
        pe = again.get(REFERENCE, {}, "cleats", 20.0)
        assert g.a_w > 0 and pe.a_w > 0 and g.a_w != pe.a_w
        twin = again.get(ORACLE_PREFIX + "groundhook", soft, "cleats", 20.0)
        assert twin.a_w > 0 and twin.a_w != g.a_w  # the twin ran on the true velocities, not the estimate
    path.write_text("alpha,d_min,d_max,road,speed_kmh,az_rms,rms_change_pct\n")
    with pytest.raises(TuningError, match="holds other runs"):
        RunCache(path, None)


def test_tune_refuses_to_mix_scenario_sets_in_one_folder(tmp_path: Path) -> None:
    from rig.comfort.law_search import tune_laws

    (tmp_path / "tuned_laws.json").write_text(json.dumps({"set": "thesis", "scenarios": [{"road": "x"}]}))
    with pytest.raises(TuningError, match="tuned on other scenarios"):
        tune_laws(["groundhook"], ["comfort"], SCEN, "tuning", tmp_path)


def test_a_run_cut_off_mid_line_is_dropped_and_the_rest_kept(tmp_path: Path) -> None:
    path = tmp_path / "tune_runs.csv"
    good = "groundhook,\"{\"\"d_max\"\": 6000.0, \"\"d_min\"\": 1000.0}\",cleats,20,0.5,0.6,0.2,3,0.03\n"
    path.write_text(",".join(("law", "params", "road", "speed_kmh", "a_w", "az_rms", "tyre_load_rms_rel",
                              "tyre_liftoffs", "peak_compression_m")) + "\n" + good + "groundhook,\"{\"\"d_ma")
    cache = RunCache(path, None)
    assert len(cache.rows) == 1
    assert cache.get("groundhook", {"d_min": 1000.0, "d_max": 6000.0}, "cleats", 20.0).tyre_liftoffs == 3
    assert path.read_text().endswith(good)  # the fragment is gone, so the next run starts on its own line


def test_the_tuned_file_records_how_fine_each_search_was(tmp_path: Path, monkeypatch) -> None:
    """tuned_laws.json says which --min-step and --max-iterations found each setting."""
    import contextlib

    import rig.comfort.law_search as ls
    import rig.dist.cluster as cluster

    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: contextlib.nullcontext(None))
    monkeypatch.setattr(ls, "RunCache", lambda *a, **k: AnalyticRuns())
    doc = ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", tmp_path, min_step=1.0 / 32.0,
                       max_iterations=12)
    entry = json.loads((tmp_path / "tuned_laws.json").read_text())["laws"]["skyhook-linear"]["comfort"]
    assert entry["search"] == {"min_step": 1.0 / 32.0, "max_iterations": 12}
    assert entry == doc["laws"]["skyhook-linear"]["comfort"] and "oracle_gap_pct_max" not in entry
    doc = ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", tmp_path, max_oracle_gap_pct=0.5)
    entry = doc["laws"]["skyhook-linear"]["comfort"]
    assert entry["search"]["max_oracle_gap_pct"] == 0.5 and 0.0 <= entry["oracle_gap_pct_max"] <= 0.5


def test_the_shipped_settings_were_tuned_with_the_gap_to_the_oracle_capped() -> None:
    """rig/comfort/tuned/: every law's setting in each mode records the cap it was searched under, and one
    that meets the mode is within it on every tuning scenario (the held-out goal taken as a tuning constraint)."""
    from rig.comfort.tuned import load_tuned

    for law, modes in load_tuned().laws.items():
        for mode, entry in modes.items():
            cap = entry["search"]["max_oracle_gap_pct"]
            assert cap == 5.0, (law, mode)
            if entry["meets_limits"]:
                assert entry["oracle_gap_pct_max"] <= cap, (law, mode)


def test_runs_under_sensor_errors_meet_their_scenarios_draw() -> None:
    """Every setting meets the same errors on a scenario (its position's draw); another scenario, another draw;
    exact sensors are what a run without conditions gets."""
    from rig.comfort.law_search import run_point
    from rig.comfort.tune_conditions import RunConditions

    soft = {"d_min": 1000.0, "d_max": 6000.0}
    noisy = RunConditions("production")
    exact = run_point("groundhook", soft, "cleats", 20.0)["a_w"]
    first = run_point("groundhook", soft, "cleats", 20.0, noisy, 0)["a_w"]
    assert first != exact
    assert run_point("groundhook", soft, "cleats", 20.0, noisy, 0)["a_w"] == first  # the same draw again
    assert run_point("groundhook", soft, "cleats", 20.0, noisy, 1)["a_w"] != first
    assert run_point("groundhook", soft, "cleats", 20.0, RunConditions(law_bias_time_s=2.0))["a_w"] != exact


def test_a_folder_holds_runs_made_under_one_kind_of_sensors(tmp_path: Path, monkeypatch) -> None:
    import contextlib

    import rig.comfort.law_search as ls
    import rig.dist.cluster as cluster
    from rig.comfort.tune_conditions import RunConditions, TuneConditionsError

    monkeypatch.setattr(cluster, "dask_client", lambda *a, **k: contextlib.nullcontext(None))
    seen = []

    def runs(path, client, progress, conditions, positions):
        seen.append((conditions, positions))
        return AnalyticRuns()
    monkeypatch.setattr(ls, "RunCache", runs)
    noisy = RunConditions("production", 2.0)
    doc = ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", tmp_path / "a", conditions=noisy)
    assert doc["sensor_errors"] == "production" and doc["law_bias_time_s"] == 2.0
    assert seen[-1] == (noisy, {("iso8608-C:seed=1", 30.0): 0, ("waves", 50.0): 1})
    ls.tune_laws(["skyhook-linear"], ["balanced"], SCEN, "tuning", tmp_path / "a", conditions=noisy)  # resumes
    with pytest.raises(TuneConditionsError, match="made with the production sensor errors and the law's DC blocker "
                       "at 2 s, not with exact sensors: use another --out"):
        ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", tmp_path / "a")
    old = tmp_path / "old"  # runs from before the conditions were recorded: exact
    old.mkdir()
    (old / "tune_runs.csv").write_text(",".join(ls.FIELDS) + "\n")
    (old / "tune_runs.csv").write_text((old / "tune_runs.csv").read_text() + "x\n")
    with pytest.raises(TuneConditionsError, match="holds runs made with exact sensors"):
        ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", old, conditions=RunConditions("production"))
    assert ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", old)["sensor_errors"] == "exact"

    def interrupted(*a):
        raise KeyboardInterrupt
    monkeypatch.setattr(ls, "RunCache", interrupted)
    with pytest.raises(KeyboardInterrupt):  # stopped before its first run: the conditions are on disk already
        ls.tune_laws(["skyhook-linear"], ["comfort"], SCEN, "tuning", tmp_path / "b", conditions=noisy)
    assert json.loads((tmp_path / "b" / "tuned_laws.json").read_text())["sensor_errors"] == "production"


def test_a_run_off_the_set_has_no_seed_for_its_errors(tmp_path: Path) -> None:
    from rig.comfort.tune_conditions import RunConditions

    cache = RunCache(tmp_path / "tune_runs.csv", None, conditions=RunConditions("production"),
                     positions={("waves", 50.0): 1})
    assert cache._position("waves", 50.0) == 1
    with pytest.raises(TuningError, match="not a scenario of the set"):
        cache._position("cleats", 20.0)
    assert RunCache(tmp_path / "tune_runs.csv", None)._position("cleats", 20.0) == 0
