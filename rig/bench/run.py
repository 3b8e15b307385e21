"""``rig run`` / ``rig up``: hub, logger, ECU and plant as separate processes for one scenario.

The hub listens on 127.0.0.1 on a free port (so runs can go side by side);
the logger writes the candump log; the ECU and the plant join the hub. The run
ends when the plant ends (``rig run``) or on Ctrl-C / SIGTERM (``rig up``);
then every process is stopped and the exit code says whether all of them
succeeded.
"""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common.summary import SUMMARY_FLAG, read_summary, summary_line
from dbc.contract import default_contract
from rig.bench.launcher import READY_TIMEOUT_S, Bench


@dataclass(frozen=True)
class BenchOptions:
    road: str
    speed_kmh: float
    duration_s: float | None
    mode: str = "lockstep"
    controller: str = "passive"
    model: str | None = None
    oracle: bool = False
    rate_hz: float = field(default_factory=lambda: default_contract().cycle_rate_hz)
    log: str | None = None
    record: str | None = None
    seed: int | None = None
    host: str = "127.0.0.1"
    rt_priority: int = 0
    params: str | None = None
    """TOML file with the controller's parameters."""
    road_repeat: str | int = "auto"
    """How a road file shorter than the run is repeated (``plant run --road-repeat``)."""


@dataclass(frozen=True)
class BenchOutcome:
    """How a bench run ended: every process's exit code and the nodes' JSON summaries."""

    exit_codes: dict[str, int]
    plant: dict[str, Any] | None = None
    """The plant's ``--summary-json`` (None if it wrote none)."""
    ecu: dict[str, Any] | None = None
    """The ECU's ``--summary-json`` (None if it wrote none)."""
    error: str = ""
    """The last error line a process printed, when a summary is missing."""

    @property
    def ok(self) -> bool:
        return all(code == 0 for code in self.exit_codes.values())

    @property
    def plant_summary(self) -> str:
        """One line for people: ``plant {...}`` (counts as integers), or the error that stopped the run."""
        return summary_line("plant", self.plant) if self.plant is not None else self.error


def _bus(url: str) -> list[str]:
    return ["--interface", "remote", "--channel", url]


def run_bench(opt: BenchOptions, should_stop=lambda: False) -> BenchOutcome:
    """Start everything, run the scenario, stop everything; never leaves a process behind."""
    with tempfile.TemporaryDirectory(prefix="rig-run-") as tmp, Bench(rt_priority=opt.rt_priority) as bench:
        summaries = {name: str(Path(tmp) / f"{name}.json") for name in ("plant", "ecu")}
        url = bench.start_hub(host=opt.host)
        if opt.log:
            Path(opt.log).parent.mkdir(parents=True, exist_ok=True)
            logger = bench.start("logger", ["-m", "rig.bench.logger", *_bus(url), "--out", opt.log])
            logger.wait_ready("logger ready", READY_TIMEOUT_S)
        ecu_args = ["-m", "ecu", "run", "--controller", opt.controller, "--rate", str(opt.rate_hz), *_bus(url),
                    SUMMARY_FLAG, summaries["ecu"]]
        if opt.model:
            ecu_args += ["--model", opt.model]
        if opt.oracle:
            ecu_args.append("--oracle")
        if opt.params:
            ecu_args += ["--params", opt.params]
        ecu = bench.start("ecu", ecu_args)
        ecu.wait_ready("READY", READY_TIMEOUT_S)
        plant_args = ["-m", "plant", "run", "--road", opt.road, "--speed", str(opt.speed_kmh), "--mode", opt.mode,
                      "--rate", str(opt.rate_hz), *_bus(url), SUMMARY_FLAG, summaries["plant"]]
        if opt.duration_s is not None:
            plant_args += ["--duration", str(opt.duration_s)]
        if opt.record:
            plant_args += ["--record", opt.record]
        if opt.seed is not None:
            plant_args += ["--seed", str(opt.seed)]
        if opt.road_repeat != "auto":
            plant_args += ["--road-repeat", str(opt.road_repeat)]
        plant = bench.start("plant", plant_args)
        plant.wait_ready("READY", READY_TIMEOUT_S)
        while plant.proc.poll() is None and not should_stop():
            with contextlib.suppress(subprocess.TimeoutExpired):  # keep polling the stop flag
                plant.proc.wait(0.2)
        codes = bench.stop_all()
        errors = [ln.strip() for c in bench.children for ln in c.stderr_tail if "error:" in ln]
        return BenchOutcome(codes, read_summary(summaries["plant"]), read_summary(summaries["ecu"]),
                            errors[-1] if errors else "")
