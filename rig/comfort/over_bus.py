"""The comfort evaluation's closed loops through real processes: plant and ECU over the hub, in lock-step.

Lock-step makes the bus run exact, so this returns the same numbers as the
in-process loop of :mod:`rig.comfort.runs` (a test holds it to that); the
passive reference has no ECU and runs in-process either way.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from plant.sim_result import SimResult, read_parquet
from rig.bench.launcher import LaunchError
from rig.bench.run import BenchOptions, run_bench
from rig.comfort.runs import LEAD_S, SHIPPED_MODEL, WINDOW_S, System, simulate


def simulate_over_bus(system: System, road_name: str, speed_kmh: float, model: str | Path = SHIPPED_MODEL,
                      duration_s: float = LEAD_S + WINDOW_S) -> SimResult:
    if system.plant_passive:
        return simulate(system, road_name, speed_kmh, model, duration_s)
    with tempfile.TemporaryDirectory() as d:
        params = None
        if system.params:
            params = Path(d) / "controller.toml"
            params.write_text("[controller]\n" + "".join(f"{k} = {float(v)!r}\n" for k, v in system.params.items()))
        record = Path(d) / "plant.parquet"
        out = run_bench(BenchOptions(road=road_name, speed_kmh=speed_kmh, duration_s=duration_s, mode="lockstep",
                                     controller=system.controller, model=str(model), oracle=system.oracle,
                                     guard=system.guard,
                                     record=str(record), params=None if params is None else str(params)))
        if not out.ok:
            raise LaunchError(f"{system.name} on {road_name} at {speed_kmh:g} km/h failed over the bus: "
                              f"{out.plant_summary}")
        return read_parquet(record)
