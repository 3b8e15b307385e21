"""Operating-mode limits and the best-constant reference."""

from __future__ import annotations

from dataclasses import replace

import pytest

from rig.comfort.constant import choose, sweep
from rig.comfort.evaluate import ComfortRow
from rig.comfort.limits import limits, violations
from rig.comfort.sets import EvalScenario


def _row(system: str, a_w: float = 1.0, load: float = 0.20, lifts: int = 10, comp: float = 0.05,
         road: str = "r", speed: float = 20.0) -> ComfortRow:
    return ComfortRow(road=road, speed_kmh=speed, system=system, az_min=-1, az_max=1, az_rms=a_w, rms_change_pct=0,
                      a_w=a_w, vdv=1, mtvv=1, crest_factor=3, tyre_load_rms_rel=load, travel_rms_m=0.01,
                      travel_peak_m=comp, peak_compression_m=comp, tyre_liftoffs=lifts)


def test_comfort_and_balanced_limits_against_the_reference():
    ref = _row("passive-equivalent")
    assert violations(_row("x", load=0.25, lifts=15, comp=0.08), ref, "comfort") == []  # exactly at the limits
    broken = violations(_row("x", load=0.2501, lifts=16, comp=0.0801), ref, "comfort")
    assert len(broken) == 3 and "lift-offs 16 > 15" in broken[1]
    assert violations(_row("x", load=0.2001), ref, "balanced") and violations(ref, ref, "balanced") == []
    assert violations(_row("x", lifts=1), _row("pe", lifts=0), "comfort")  # +50 % of none is none
    assert limits("comfort").peak_compression_m == pytest.approx(0.080)
    with pytest.raises(ValueError, match="comfort, balanced"):
        limits("sport")


def test_best_constant_is_the_lowest_mean_a_w_among_those_within_limits():
    rows = []
    for road in ("a", "b"):
        rows += [_row("passive-equivalent", road=road), _row("constant-0.3A", a_w=0.7, load=0.4, road=road),
                 _row("constant-0.6A", a_w=0.9, road=road), _row("constant-1A", a_w=1.2, road=road)]
    c = choose(rows, "comfort")
    assert c.current_a == 0.6 and c.aw_change_pct_mean == pytest.approx(-10.0) and c.meets_limits
    none = choose([replace(r, tyre_liftoffs=99) if r.system.startswith("constant") else r for r in rows], "comfort")
    assert none.current_a is None and not none.meets_limits


def test_the_reference_current_is_a_candidate_and_meets_balanced_exactly():
    rows = sweep([EvalScenario("cleats", 20.0, "test")], currents=(0.3,))
    names = [r.system for r in rows]
    assert names[:2] == ["passive", "passive-equivalent"] and len(names) == 4
    pe = rows[1]
    own = next(r for r in rows if r.system.startswith("constant-0.81"))
    assert own.a_w == pe.a_w and own.tyre_liftoffs == pe.tyre_liftoffs  # the same run
    assert violations(own, pe, "balanced") == []  # so every mode has a constant that meets its limits
    assert choose(rows, "balanced").meets_limits
    only_own = [r for r in rows if r.system != "constant-0.3A"]
    assert choose(only_own, "balanced").current_a == pe_current()  # exactly: a run at it is the reference's run
    assert float(own.system.removeprefix("constant-").removesuffix("A")) == pytest.approx(pe_current(), abs=1e-6)


def pe_current() -> float:
    from rig.comfort.runs import passive_equivalent

    return passive_equivalent().constant_current_a


def test_systems_table_counts_the_scenarios_within_each_modes_limits():
    from rig.comfort.evaluate import systems_table

    rows = []
    for road, lifts in (("a", 10), ("b", 30)):  # on road b the law lifts a tyre three times as often
        rows += [_row("passive-equivalent", road=road), _row("law", lifts=lifts, road=road)]
    line = next(ln for ln in systems_table(rows).splitlines() if ln.startswith("| law |"))
    assert line.endswith("| 1/2 | 1/2 |")
