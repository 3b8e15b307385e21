"""The per-step hop traces (common/hop_trace.py) and their join (rig/bench/hop_breakdown.py).

Synthetic traces with known marks check the arithmetic: the hops of a step add up to the step, a
step the plant did not follow with the next one is left out, a step the ECU answered twice (a resend)
counts its first answer, and traces of different runs are refused.
"""

from __future__ import annotations

import numpy as np
import pytest

from common.hop_trace import HopTrace, read_csv
from ecu.cycle_trace import ECU_MARKS, CycleTrace
from plant.step_trace import PLANT_MARKS
from rig.bench.hop_breakdown import HOPS, TraceError, join, join_files


def test_marks_round_trip_through_the_csv_and_the_arrays_grow(tmp_path):
    t = HopTrace(("a", "b"), rows=2)
    for k in range(5):
        t.begin(k)
        t.mark(t.column("a"), 1.7e9 + k + 0.123456)
        if k != 3:
            t.mark(t.column("b"), 1.7e9 + k + 0.5)
    assert len(t) == 5
    back = read_csv(t.write_csv(tmp_path / "t.csv"))
    assert back["step"].tolist() == [0, 1, 2, 3, 4]
    assert back["a"] == pytest.approx(1.7e9 + np.arange(5) + 0.123456, abs=1e-6)
    assert np.isnan(back["b"][3]) and back["b"][4] == pytest.approx(1.7e9 + 4.5, abs=1e-6)


def test_a_mark_before_any_row_is_ignored_and_names_must_be_distinct():
    t = HopTrace(("a",))
    t.mark(1, 5.0)
    assert len(t) == 0
    with pytest.raises(ValueError, match="distinct"):
        HopTrace(("a", "a"))


def test_the_ecu_marks_a_command_only_in_a_row_a_sync_began():
    t = CycleTrace()
    t.command_encoded()  # a cycle before any sync (a lost sync's): nothing to mark
    assert len(t) == 0
    t.frame(10.0, 10.001)  # the step's first frame opens it
    t.frame(10.0002, 10.002)
    t.frame(10.0003, 10.003)  # the sync
    t.synced(7)
    t.command_encoded()
    t.command_encoded()  # the next cycle without a sync must not overwrite step 7's mark
    rows = t.rows()
    assert rows.shape == (1, 1 + len(ECU_MARKS)) and rows[0, 0] == 7
    assert rows[0, 1:4].tolist() == [10.0, 10.001, 10.003]
    assert rows[0, 4] >= 10.003
    t.frame(11.0, 11.001)  # the next step's first frame: a new first
    t.synced(8)
    assert t.rows()[1, 1:4].tolist() == [11.0, 11.001, 11.001]


def _synthetic(n: int, resend: int | None = None, gap: int | None = None):
    rng = np.random.default_rng(1)
    d = rng.uniform(50e-6, 300e-6, size=(n, len(HOPS)))
    starts, plant, ecu = [], {m: [] for m in ("step", *PLANT_MARKS)}, {m: [] for m in ("step", *ECU_MARKS)}
    t = 1.7e9
    for k in range(n):
        if k == gap:  # the plant's record of one step is missing: its predecessor has no next start
            t += d[k].sum()
            continue
        marks = np.cumsum(np.r_[t, d[k]])
        names = ("step_start", "stepped", "encoded", "hub_first", "first_received", "sync_received",
                 "command_encoded", "hub_command", "command_received")
        m = dict(zip(names, marks[:9], strict=True))
        plant["step"].append(k)
        for name in PLANT_MARKS:
            plant[name].append(m[name])
        for _ in range(2 if k == resend else 1):
            ecu["step"].append(k)
            for name in ECU_MARKS:
                ecu[name].append(m[name] + (1.0 if _ else 0.0))
        starts.append(t)
        t = marks[-1]
    as_arrays = lambda x: {k: np.array(v, dtype=np.int64 if k == "step" else float) for k, v in x.items()}  # noqa: E731
    return as_arrays(plant), as_arrays(ecu), d


def test_the_hops_add_up_to_the_step():
    plant, ecu, d = _synthetic(50)
    h = join(plant, ecu)
    assert h.steps.tolist() == list(range(49))  # the last step has no next start
    total = sum(h.hops.values())
    assert total == pytest.approx(h.step_s, rel=1e-12, abs=1e-9)
    for i, (name, _a, _b) in enumerate(HOPS):
        assert h.hops[name] == pytest.approx(d[:49, i], abs=1e-6)
    text = h.table()
    assert "whole step" in text and "49 steps joined" in text


def test_a_resent_step_counts_its_first_answer_and_a_gap_is_left_out():
    plant, ecu, d = _synthetic(30, resend=5, gap=12)
    h = join(plant, ecu)
    assert 5 in h.steps and 11 not in h.steps and 12 not in h.steps
    k = int(np.flatnonzero(h.steps == 5)[0])
    assert h.hops[HOPS[5][0]][k] == pytest.approx(d[5, 5], abs=1e-6)


def test_traces_of_different_runs_are_refused(tmp_path):
    plant, ecu, _ = _synthetic(10)
    ecu["step"] = ecu["step"] + 1000
    with pytest.raises(TraceError, match="no step in common"):
        join(plant, ecu)
    (tmp_path / "x.csv").write_text("hello\n")
    with pytest.raises(ValueError, match="not a hop trace"):
        join_files(tmp_path / "x.csv", tmp_path / "x.csv")
