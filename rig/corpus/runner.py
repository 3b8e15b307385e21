"""One corpus scenario simulated and written: road, vehicle variant, manoeuvre, damper policy.

Runs on a dask worker (a plain function of picklable arguments). The Parquet file holds the time,
every plant channel (what the ECU could see and the truth, as every other record) and the currents
the damper policy commanded (``command_current_fl`` ..; NaN for the passive car, whose Table 2.1
dampers take no current): a virtual sensor that uses the ECU's own commands can train on them.
The file is written atomically, so a corpus interrupted mid-scenario never holds half a file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from common.stats import rms
from dbc.contract import load_contract
from dbc.vocabulary import per_corner
from plant.driver import Steering
from plant.errors import PlantError
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sim_result import SimResult
from plant.simulator import Simulator
from plant.speed_profile import SpeedProfile
from plant.vehicle_params import VehicleParams
from rig.corpus.distribution import CURRENT_A, ScenarioDraw

COMMAND_COLUMNS = per_corner("command_current")


def steering_of(draw: ScenarioDraw) -> Steering:
    if draw.steer == "straight":
        return Steering(kind="straight", lane_keeping=True)
    return Steering(kind=draw.steer, **draw.steer_params)


def speed_profile_of(draw: ScenarioDraw) -> SpeedProfile:
    if draw.speed_profile == "accelerate":
        return SpeedProfile.accelerate(draw.speed_kmh, draw.speed_kmh + draw.speed_change_kmh)
    if draw.speed_profile == "brake":
        return SpeedProfile.brake(draw.speed_kmh, max(5.0, draw.speed_kmh - draw.speed_change_kmh))
    return SpeedProfile()


def vehicle_of(draw: ScenarioDraw) -> VehicleParams:
    return VehicleParams().with_payload(draw.payload_kg).with_tyre_stiffness_factor(draw.tyre_stiffness_factor)


def simulator_of(draw: ScenarioDraw) -> Simulator:
    """The plant of one scenario (semi-active unless the policy is the passive car)."""
    vehicle = vehicle_of(draw)
    scenario = Scenario(speed_kmh=draw.speed_kmh, duration_s=draw.duration_s, steering=steering_of(draw),
                        speed_profile=speed_profile_of(draw),
                        damper_mode="passive" if draw.policy == "passive" else "semi-active",
                        initial_current_a=draw.current_a if draw.policy == "constant" else None)
    length = road_length_for(scenario.max_speed_kmh, draw.duration_s, vehicle.wheelbase_m)
    return Simulator(make_road(draw.road, length_m=length), scenario, vehicle=vehicle)


def _random_currents(draw: ScenarioDraw, n_steps: int, dt_s: float) -> np.ndarray:
    """Piecewise-constant currents (n_steps x 4): each corner jumps to a new uniform value after a random hold."""
    rng = np.random.default_rng([draw.seed, 3])
    out = np.empty((n_steps, 4))
    for j in range(4):
        k = 0
        while k < n_steps:
            hold = max(1, round(rng.uniform(*draw.hold_s) / dt_s))
            out[k:k + hold, j] = rng.uniform(*CURRENT_A)
            k += hold
    return out


def run_draw(draw: ScenarioDraw, sensor: str | None = None) -> SimResult:
    """Simulate ``draw`` under its damper policy; the result carries the commanded currents.

    With ``sensor`` (a model path) a law draw runs on that sensor's estimates, guard off, instead of the
    oracle's: the car then goes through the states the sensor's own errors lead the law into, which is what
    a network trained on the result meets in the loop. The targets stay the bench truth either way.
    """
    sim = simulator_of(draw)
    n = round(draw.duration_s * sim.config.output_rate_hz)
    if draw.policy == "law":
        from ecu.core import EcuCore
        from rig.bench.closed_loop import run_closed_loop

        commands: list[np.ndarray] = []
        if sensor is None:
            core = EcuCore(None, draw.law, oracle=True)
        else:
            from ecu.virtual_sensor import VirtualSensor

            core = EcuCore(VirtualSensor.load(sensor), draw.law, guard=False)
        res = run_closed_loop(sim, core, load_contract(), n, commands=commands)
        cmd = np.array(commands)
    elif draw.policy == "random":
        cmd = _random_currents(draw, n, sim.config.dt_output_s)
        rows = np.array([sim.step(c) for c in cmd])
        res = SimResult.from_rows(rows, sim.config.dt_output_s, sim.describe())
    else:
        res = sim.run()
        cmd = np.full((n, 4), np.nan if draw.policy == "passive" else draw.current_a)
    columns = dict(res.columns) | {name: cmd[:, i] for i, name in enumerate(COMMAND_COLUMNS)}
    meta: dict[str, Any] = {"corpus": draw.as_dict()}
    if sensor and draw.policy == "law":
        meta["sensor_in_loop"] = Path(sensor).name
    return SimResult(columns, res.metadata | meta)


def write_draw(draw: ScenarioDraw, out_dir: str, file_name: str, sensor: str | None = None) -> dict[str, Any]:
    """Simulate and write one scenario; what the manifest keeps of it (runs on a worker).

    A scenario the vehicle model cannot complete (a spin, a roll-over, an undrivable road) is not an
    error of the corpus: it is listed with ``failed`` and its reason, and not run again on a resume.
    """
    from rig.sensor.dataset import content_hash

    try:
        res = run_draw(draw, sensor)
    except PlantError as exc:  # beyond the car (it spun, rolled): kept in the manifest with the reason
        return {"index": draw.index, "file": None, "failed": str(exc), "spec": draw.as_dict()}
    path = Path(out_dir) / file_name
    res.to_parquet(path)
    return {"index": draw.index, "file": file_name, "rows": len(res), "content_hash": content_hash(res.columns),
            "az_rms_mps2": rms(res["az_cog"]),
            "spec": draw.as_dict()}

