"""``rig run`` / ``rig up``: hub, logger, ECU and plant as separate processes for one scenario.

The hub listens on 127.0.0.1 on a free port (so runs can go side by side);
the logger writes the candump log; the ECU and the plant join the hub. The run
ends when the plant ends (``rig run``) or on Ctrl-C / SIGTERM (``rig up``);
then every process is stopped and the exit code says whether all of them
succeeded.
"""

from __future__ import annotations

import contextlib
import re
import subprocess
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.summary import SUMMARY_FLAG, read_summary, summary_line
from dbc.contract import default_contract, load_contract
from rig.bench.launcher import OBSERVER_NICE, READY_TIMEOUT_S, Bench
from rig.dashboard import READY_PREFIX as DASHBOARD_READY


@dataclass(frozen=True)
class BenchOptions:
    road: str
    speed_kmh: float
    duration_s: float | None
    mode: str = "lockstep"
    controller: str = "passive"
    model: str | None = None
    oracle: bool = False
    guard: bool = True
    """The ECU's out-of-domain guard (False: ``ecu run --no-guard``, as the thesis ran its network)."""
    rate_hz: float | None = None
    """Cycle rate [Hz]; None: the DBC's (100 Hz for suspension.dbc, 500 Hz for dbc/suspension_fd.dbc)."""
    log: str | None = None
    record: str | None = None
    seed: int | None = None
    host: str = "127.0.0.1"
    rt_priority: int = 0
    observer_nice: int = OBSERVER_NICE
    """Niceness of the logger and the dashboard (0: the same priority as the plant, ECU and hub)."""
    params: str | None = None
    """TOML file with the controller's parameters."""
    tuned_params: Mapping[str, float] | None = None
    """The controller's parameters as values (``rig run --tuned``): written to a TOML file for the ECU."""
    vehicle: str | None = None
    """TOML file with the vehicle's parameters (``plant params`` writes the defaults)."""
    dbc: str | None = None
    """The DBC every node reads (None: the project's)."""
    port: int = 0
    """The hub's TCP port on ``host`` (0 = any free port, so runs can go side by side)."""
    dashboard_port: int | None = None
    """Start ``rig dashboard`` on this port (0 = any free port); None: no dashboard."""
    road_repeat: str | int = "auto"
    """How a road file shorter than the run is repeated (``plant run --road-repeat``)."""
    trace_dir: str | None = None
    """Lock-step: the plant and the ECU write their per-step hop traces here (``plant_trace.csv``,
    ``ecu_trace.csv``: ``--trace``; ``benchmarks/step_breakdown.py`` joins them)."""
    fmu: str | None = None
    """Run this co-simulation FMU as the plant (``plant run --fmu``); road, speed and vehicle are then its own."""
    fmu_map: str | None = None
    """The map file of ``fmu`` (``plant run --map``)."""

    @property
    def cycle_rate_hz(self) -> float:
        """``rate_hz``, or the cycle rate of the DBC the nodes read."""
        if self.rate_hz:
            return self.rate_hz
        return (load_contract(self.dbc) if self.dbc else default_contract()).cycle_rate_hz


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
    record: dict[str, Any] | None = None
    """The plant's record (columns by name) of a run with a duration or a ``record`` file."""

    @property
    def ok(self) -> bool:
        return all(code == 0 for code in self.exit_codes.values())

    @property
    def steps(self) -> int:
        """Steps the plant ran (0 when it wrote no summary)."""
        return int((self.plant or {}).get("steps", 0))

    @property
    def plant_summary(self) -> str:
        """One line for people: ``plant {...}`` (counts as integers), or the error that stopped the run."""
        return summary_line("plant", self.plant) if self.plant is not None else self.error


def _bus(url: str) -> list[str]:
    return ["--interface", "remote", "--channel", url]


def _vehicle_args(opt: BenchOptions) -> list[str]:
    """What ``plant run`` is told about the car: an FMU and its map, or the built-in plant's road and vehicle."""
    if opt.fmu:
        return ["--fmu", opt.fmu, "--map", opt.fmu_map or ""]
    args = ["--road", opt.road, "--speed", str(opt.speed_kmh)]
    if opt.vehicle:
        args += ["--vehicle", opt.vehicle]
    if opt.seed is not None:
        args += ["--seed", str(opt.seed)]
    if opt.road_repeat != "auto":
        args += ["--road-repeat", str(opt.road_repeat)]
    return args


def run_bench(opt: BenchOptions, should_stop=lambda: False,
              on_running: Callable[[dict[str, str]], None] | None = None) -> BenchOutcome:
    """Start everything, run the scenario, stop everything; never leaves a process behind.

    ``on_running(urls)`` is called once the plant has sent its first step (not when it was merely
    started), with ``{"hub": ws://..., "dashboard": http://...}`` (the dashboard's only if one runs),
    so ``rig up`` says "running" only about a bench that runs.
    """
    with tempfile.TemporaryDirectory(prefix="rig-run-") as tmp, Bench(rt_priority=opt.rt_priority) as bench:
        summaries = {name: str(Path(tmp) / f"{name}.json") for name in ("plant", "ecu")}
        record = opt.record or (str(Path(tmp) / "plant.parquet") if opt.duration_s is not None else None)
        url = bench.start_hub(host=opt.host, port=opt.port)
        dbc = ["--dbc", opt.dbc] if opt.dbc else []
        urls = {"hub": url}
        if opt.dashboard_port is not None and not should_stop():
            dash = bench.start("dashboard", ["-m", "rig", "dashboard", *_bus(url), "--port", str(opt.dashboard_port),
                                             "--host", opt.host, *dbc], realtime=False, nice=opt.observer_nice)
            line = dash.wait_ready(DASHBOARD_READY, READY_TIMEOUT_S, should_stop) or ""
            found = re.search(r"(http://\S+)", line)
            if found:
                urls["dashboard"] = found.group(1)
        if opt.log:
            Path(opt.log).parent.mkdir(parents=True, exist_ok=True)
            logger = bench.start("logger", ["-m", "rig.bench.logger", *_bus(url), "--out", opt.log, *dbc],
                                 realtime=False, nice=opt.observer_nice)
            logger.wait_ready("logger ready", READY_TIMEOUT_S, should_stop)
        ecu_args = ["-m", "ecu", "run", "--controller", opt.controller, "--rate", str(opt.cycle_rate_hz), *_bus(url),
                    SUMMARY_FLAG, summaries["ecu"], *dbc]
        if opt.model:
            ecu_args += ["--model", opt.model]
        if opt.oracle:
            ecu_args.append("--oracle")
        if opt.trace_dir:
            Path(opt.trace_dir).mkdir(parents=True, exist_ok=True)
            ecu_args += ["--trace", str(Path(opt.trace_dir) / "ecu_trace.csv")]
        if not opt.guard:
            ecu_args.append("--no-guard")
        if opt.params:
            ecu_args += ["--controller-params", opt.params]
        elif opt.tuned_params:
            from ecu.controllers import write_controller_toml

            ecu_args += ["--controller-params", write_controller_toml(Path(tmp) / "controller.toml", opt.tuned_params)]
        ecu = bench.start("ecu", ecu_args) if not should_stop() else None
        if ecu is not None:
            ecu.wait_ready("READY", READY_TIMEOUT_S, should_stop)
        plant_args = ["-m", "plant", "run", *_vehicle_args(opt), "--mode", opt.mode,
                      "--rate", str(opt.cycle_rate_hz), *_bus(url), SUMMARY_FLAG, summaries["plant"], *dbc]
        if opt.duration_s is not None:
            plant_args += ["--duration", str(opt.duration_s)]
        if record:
            plant_args += ["--record", record]
        if opt.trace_dir and opt.mode == "lockstep":
            plant_args += ["--trace", str(Path(opt.trace_dir) / "plant_trace.csv")]
        plant = bench.start("plant", plant_args) if not should_stop() else None  # Ctrl-C in start-up: no run
        if plant is not None and plant.wait_ready("READY", READY_TIMEOUT_S, should_stop) is not None \
                and on_running is not None and plant.wait_ready("STEPPING", READY_TIMEOUT_S, should_stop) is not None:
            on_running(urls)
        while plant is not None and plant.proc.poll() is None and not should_stop():
            with contextlib.suppress(subprocess.TimeoutExpired):  # keep polling the stop flag
                plant.proc.wait(0.2)
        codes = bench.stop_all()
        errors = [ln.strip() for c in bench.children for ln in c.stderr_tail if "error:" in ln]
        rec = None
        if record and Path(record).is_file():
            from plant.sim_result import read_parquet

            rec = dict(read_parquet(record).columns)
        return BenchOutcome(codes, read_summary(summaries["plant"]), read_summary(summaries["ecu"]),
                            errors[-1] if errors else "", rec)
