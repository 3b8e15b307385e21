"""Shared by the derived-input tests: a tiny residual model, and one closed loop run through the ECU and offline.

A model must see in the ECU exactly what it saw offline (training, evaluation), so these tests
drive a real closed loop (plant + EcuCore, 300 cycles of cleats at 20 km/h under skyhook-linear)
and compare the ECU's estimates with ``rig.sensor.evaluate.predict`` on the same columns.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ecu.derived_inputs import COMMAND_INPUTS, KF_INPUTS
from plant.layout import CH
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator


def tiny_residual_model(path: Path, inputs: Sequence[str], seed: int, boost: Sequence[str] = (),
                        metadata: dict[str, str] | None = None) -> Path:
    """A random 2-sample network over ``inputs`` correcting the filter; the ``boost`` inputs weigh 10x;
    ``metadata`` added to its own."""
    from rig.sensor.export import mlp_to_onnx, save_onnx
    from rig.sensor.train import MlpWeights

    inputs = tuple(inputs)
    n = 2 * len(inputs)
    rng = np.random.default_rng(seed)
    w1 = rng.normal(0, 0.1, (n, 8))
    for name in boost:  # both samples of the window
        w1[[inputs.index(name), len(inputs) + inputs.index(name)]] *= 10.0
    w = MlpWeights(np.zeros(n), np.ones(n), ((w1, np.zeros(8)), (rng.normal(0, 0.1, (8, 4)), np.zeros(4))))
    last = len(inputs)
    model = mlp_to_onnx(w, inputs, ["zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr"],
                        {"window": "2", **(metadata or {})}, residual_of=[last + inputs.index(k) for k in KF_INPUTS])
    return save_onnx(model, path)


def ecu_against_offline(model: Path, cycles: int = 300):
    """(ECU estimates, offline estimates, the loop's columns, the currents applied, the core) of one loop."""
    from ecu.core import EcuCore
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.evaluate import predict

    sim = Simulator(make_road("cleats", length_m=road_length_for(20.0, 4.0)),
                    Scenario(speed_kmh=20.0, duration_s=4.0, damper_mode="semi-active"))
    core = EcuCore(VirtualSensor.load(model), "skyhook-linear")
    applied = [np.full(4, core.cal.failsafe_current_a)]
    rows = [sim.step(applied[0])]
    est = []
    for _ in range(cycles):
        out = core.cycle({n: float(rows[-1][CH[n]]) for n in CH})
        est.append(out.estimates_mps)
        applied.append(out.currents_a.copy())
        rows.append(sim.step(out.currents_a))
    rows_a, cmd = np.array(rows[:-1]), np.array(applied[:-1])
    cols = {n: rows_a[:, i] for n, i in CH.items()} | {c: cmd[:, j] for j, c in enumerate(COMMAND_INPUTS)}
    offline = predict(VirtualSensor.load(model), cols)
    return np.array(est), offline, cols, applied, core
