"""Real time over the real hub with real processes; the assertions are on the candump log."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from dbc.contract import load_contract
from plant.sim_result import read_parquet
from rig.bench.decode import read_log
from rig.bench.run import BenchOptions, run_bench

CANDUMP_LINE = re.compile(r"^\(\d+\.\d{6}\) \S+ [0-9A-F]{3}#[0-9A-F]{16}$")


@pytest.fixture(scope="module")
def realtime_log(tmp_path_factory: pytest.TempPathFactory, vs_model: Path) -> Path:
    out = tmp_path_factory.mktemp("rt")
    log = out / "run.log"
    outcome = run_bench(BenchOptions(road="fatigue", speed_kmh=20.0, duration_s=8.0, mode="realtime",
                                     controller="skyhook-2state", model=str(vs_model), log=str(log),
                                     record=str(out / "plant.parquet")))
    assert outcome.ok, outcome
    return log


def test_log_is_candump_format(realtime_log: Path) -> None:
    lines = realtime_log.read_text().splitlines()
    assert len(lines) > 8 * 100 * 10
    assert all(CANDUMP_LINE.match(line) for line in lines)


def test_every_frame_valid_and_counters_continuous(realtime_log: Path) -> None:
    frames = list(read_log(realtime_log))
    bad = [f for f in frames if not f.decoded.ok]
    assert bad == []
    by_id = defaultdict(list)
    for f in frames:
        by_id[f.decoded.name].append(f.decoded.counter)
    contract = load_contract()
    assert set(by_id) == set(contract.names)  # every message of the contract was on the bus
    for name, counters in by_id.items():
        steps = np.diff(counters) % 16
        assert np.all(steps == 1), name


def test_plant_summary_reports_its_wake_up_lateness(realtime_log: Path) -> None:
    node = read_parquet(realtime_log.parent / "plant.parquet").metadata["node"]
    late = [node[f"wake_late_{k}_us"] for k in ("p50", "p99", "p999", "max")]
    assert late == sorted(late) and late[0] >= 0.0, node
    assert late[0] < 10_000.0  # the median cycle starts well within its period (missed ones are counted apart)


def test_cycle_times_within_10_percent(realtime_log: Path) -> None:
    frames = list(read_log(realtime_log))
    times = defaultdict(list)
    for f in frames:
        times[f.decoded.name].append(f.timestamp)
    for name, t in times.items():
        dt = np.diff(np.array(t))[10:]  # skip start-up
        assert abs(np.median(dt) - 0.010) <= 0.001, (name, np.median(dt))
        assert abs(np.mean(dt) - 0.010) <= 0.001, (name, np.mean(dt))


def test_ecu_answers_every_cycle(realtime_log: Path) -> None:
    frames = list(read_log(realtime_log))
    syncs = [int(f.decoded.values["step"]) for f in frames if f.decoded.name == "RIG_STEP_SYNC"]
    echoes = [int(f.decoded.values["step_echo"]) for f in frames if f.decoded.name == "ECU_DAMPER_CMD"]
    assert len(syncs) >= 790
    assert len(echoes) >= len(syncs) - 1
    assert echoes[: len(syncs) - 1] == [s % 256 for s in syncs[: len(echoes)]][: len(syncs) - 1]


def test_nodes_report_their_summary_as_json(tmp_path: Path, vs_model: Path) -> None:
    """`--summary-json`: the parent reads counts as integers from a file, not from text on stderr."""
    outcome = run_bench(BenchOptions(road="cleats", speed_kmh=20.0, duration_s=1.0, mode="lockstep",
                                     controller="skyhook-2state", model=str(vs_model)))
    assert outcome.ok, outcome
    plant, ecu = outcome.plant, outcome.ecu
    assert plant is not None and ecu is not None
    assert plant["steps"] == 100 and type(plant["steps"]) is int
    assert all(type(plant[k]) is int for k in ("frames_sent", "commands_applied", "invalid_frames", "missed_cycles"))
    assert isinstance(plant["latency_p99_us"], float)
    assert 99 <= ecu["cycles"] <= 100 and type(ecu["cycles"]) is int  # the last answer may race the stop
    assert sum(ecu["state_cycles"].values()) == ecu["cycles"]
    assert outcome.plant_summary.startswith("plant {") and '"steps": 100,' in outcome.plant_summary
