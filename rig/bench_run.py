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
from dataclasses import dataclass
from pathlib import Path

from rig.launcher import Bench, LaunchError

READY_TIMEOUT_S = 60.0
_URL_RE = re.compile(r"(ws://\S+)")


@dataclass(frozen=True)
class BenchOptions:
    road: str
    speed_kmh: float
    duration_s: float | None
    mode: str = "lockstep"
    controller: str = "passive"
    model: str | None = None
    oracle: bool = False
    rate_hz: float = 100.0
    log: str | None = None
    record: str | None = None
    seed: int | None = None
    host: str = "127.0.0.1"
    rt_priority: int = 0
    params: str | None = None
    """TOML file with the controller's parameters."""


@dataclass(frozen=True)
class BenchOutcome:
    exit_codes: dict[str, int]
    plant_summary: str

    @property
    def ok(self) -> bool:
        return all(code == 0 for code in self.exit_codes.values())


def _bus(url: str) -> list[str]:
    return ["--interface", "remote", "--channel", url]


def run_bench(opt: BenchOptions, should_stop=lambda: False) -> BenchOutcome:
    """Start everything, run the scenario, stop everything; never leaves a process behind."""
    with Bench(rt_priority=opt.rt_priority) as bench:
        hub = bench.start("hub", ["-m", "rig.hub", "--host", opt.host, "--port", "0"])
        match = _URL_RE.search(hub.wait_ready("hub listening on", READY_TIMEOUT_S))
        if match is None:
            raise LaunchError("the hub did not say where it listens")
        url = match.group(1)
        if opt.log:
            Path(opt.log).parent.mkdir(parents=True, exist_ok=True)
            logger = bench.start("logger", ["-m", "rig.can_logger", *_bus(url), "--out", opt.log])
            logger.wait_ready("logger ready", READY_TIMEOUT_S)
        ecu_args = ["-m", "ecu", "run", "--controller", opt.controller, "--rate", str(opt.rate_hz), *_bus(url)]
        if opt.model:
            ecu_args += ["--model", opt.model]
        if opt.oracle:
            ecu_args.append("--oracle")
        if opt.params:
            ecu_args += ["--params", opt.params]
        ecu = bench.start("ecu", ecu_args)
        ecu.wait_ready("READY", READY_TIMEOUT_S)
        plant_args = ["-m", "plant", "run", "--road", opt.road, "--speed", str(opt.speed_kmh), "--mode", opt.mode,
                      "--rate", str(opt.rate_hz), *_bus(url)]
        if opt.duration_s is not None:
            plant_args += ["--duration", str(opt.duration_s)]
        if opt.record:
            plant_args += ["--record", opt.record]
        if opt.seed is not None:
            plant_args += ["--seed", str(opt.seed)]
        plant = bench.start("plant", plant_args)
        plant.wait_ready("READY", READY_TIMEOUT_S)
        while plant.proc.poll() is None and not should_stop():
            with contextlib.suppress(subprocess.TimeoutExpired):  # keep polling the stop flag
                plant.proc.wait(0.2)
        codes = bench.stop_all()
        summary = next((ln.strip() for ln in reversed(plant.stderr_tail) if ln.startswith("plant {")), "")
        errors = [ln.strip() for c in bench.children for ln in c.stderr_tail if "error:" in ln]
        if errors and not summary:
            summary = errors[-1]
    return BenchOutcome(codes, summary)
