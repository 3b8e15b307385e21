"""The evaluation's road sets are disjoint, drivable and span the speeds the issue asks for."""

from __future__ import annotations

import re

import pytest

from plant.roads.registry import make_road, road_length_for
from plant.roads.spec import parse_road_spec
from rig.comfort.sets import SET_NAMES, scenarios


def _seeds(name: str) -> set[int]:
    return {int(m) for s in scenarios(name) for m in re.findall(r"seed=(\d+)", s.road)}


def test_sets_share_no_road_realisation():
    roads = {name: {s.road for s in scenarios(name)} for name in SET_NAMES}
    assert roads["thesis"].isdisjoint(roads["tuning"]) and roads["thesis"].isdisjoint(roads["held-out"])
    assert roads["tuning"].isdisjoint(roads["held-out"])
    assert _seeds("tuning").isdisjoint(_seeds("held-out"))
    assert all(101 <= s <= 199 for s in _seeds("tuning")) and all(201 <= s <= 299 for s in _seeds("held-out"))
    tuning_families = {s.family for s in scenarios("tuning")}
    assert "corrugations" in {s.family for s in scenarios("held-out")} - tuning_families  # a family never tuned on
    for name in ("tuning", "held-out"):  # no set reuses a thesis road as it is
        assert all(":" in s.road for s in scenarios(name))


@pytest.mark.parametrize("name", ["tuning", "held-out"])
def test_every_scenario_parses_builds_and_spans_10_to_80_kmh(name: str):
    sc = scenarios(name)
    speeds = [s.speed_kmh for s in sc]
    assert min(speeds) <= 15 and max(speeds) >= 80 and len(sc) >= 12
    for s in sc:
        parse_road_spec(s.road)
        make_road(s.road, length_m=road_length_for(s.speed_kmh, 30.0), lazy=True)


def test_thesis_set_is_the_twelve_thesis_scenarios():
    assert len(scenarios("thesis")) == 12
    with pytest.raises(ValueError, match="thesis, tuning, held-out"):
        scenarios("validation")


@pytest.mark.parametrize(("argv", "says"), [
    (["tune", "--out", "{d}", "--set", "held-out"], "tuning on it would make every held-out figure in-sample"),
    (["evaluate-comfort", "--out", "{d}", "--set", "held-out", "--road", "cleats"], "give --set or --road/--speed"),
    (["evaluate-comfort", "--out", "{d}", "--set", "validation"], "invalid choice: 'validation'"),
    (["tune", "--out", "{d}", "--law", "constant", "groundhook"], "--law constant is its own sweep"),
    (["tune", "--out", "{d}", "--law", "groundhook", "--alpha", "0.2"], "with --law skyhook-linear only"),
    (["tune", "--out", "{d}", "--set", "thesis", "--road", "cleats"], "the law search runs on a road set"),
    (["tune", "--out", "{d}", "--law", "passive"], "invalid choice: 'passive'"),
    (["tune", "--out", "{d}", "--min-step", "0.5"], "not a fraction of the range in (0, 0.25]"),
    (["tune", "--out", "{d}", "--max-iterations", "0"], "must be a whole number >= 1"),
    (["tune", "--out", "{d}", "--law", "constant", "--max-oracle-gap", "5"], "a constraint of the law search"),
    (["tune", "--out", "{d}", "--max-oracle-gap", "-1"], "must be a positive number, got -1"),
    (["tune", "--out", "{d}", "--law", "constant", "--sensor-errors", "production"], "a constant current reads no"),
    (["tune", "--out", "{d}", "--alpha", "0.2", "--law-bias-time", "2"], "apply to the law search"),
    (["tune", "--out", "{d}", "--sensor-errors", "mems"], "invalid choice: 'mems'"),
    (["tune", "--out", "{d}", "--law-bias-time", "0.01"], "--law-bias-time"),
    (["evaluate-comfort", "--out", "{d}", "--set", "held-out", "--systems", "add"], "applies to --set thesis only"),
    (["evaluate-comfort", "--out", "{d}", "--set", "held-out", "--tuned", "{d}/none"], "tuned_laws.json: not found"),
    (["evaluate-comfort", "--out", "{d}", "--tuned", "{d}"], "--tuned applies to --set tuning|held-out"),
    (["report", "--out", "{d}", "--held-out", "{d}", "--readme", "{d}/none.md"], "none.md: not found"),
    (["report", "--out", "{d}", "--held-out", "{d}"], "no headline.json"),
])
def test_set_misuse_is_one_line(argv, says, tmp_path, capfd):
    from tests.test_bad_input import assert_one_line_error, run_in_process

    code, err = run_in_process("rig", [a.format(d=tmp_path) for a in argv], capfd)
    assert_one_line_error(code, err, (says,))
