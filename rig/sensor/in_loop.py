"""The virtual sensor's accuracy in the loop: under each tuned law, on the semi-active car it controls.

Why: a sensor scored on passive drives is scored on the wrong car. Under a law the dampers are
softer or harder than passive and the wheel velocities differ (0.48 against 0.30 m/s RMS under
skyhook on the thesis roads), and the law's own commands are what a current-aware network reads.
Each scenario of a set is driven by the ECU with ``model`` as its sensor and each tuned law's
comfort-mode parameters (rig/comfort/tuned/); the estimate the ECU computed each cycle is scored
against the bench truth of the same cycle, after the 10 s lead-in. Rows are ``SetSensorRow`` with
``variant`` = ``in-loop <law>``, so they land in the same sensor_metrics.csv; with the production sensor
errors on (the ``noise`` variant: scenario k with the biases and noise of the sensor evaluation's own
draw, ``NOISE_SEED + k``) ``in-loop <law> noise``. Why both: the ECU in a car reads noisy sensors
while its law moves the dampers, and only the two together are what it will run with.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from dbc.contract import load_contract
from dbc.vocabulary import CORNERS
from ecu.core import NO_FAULT, EcuCore
from ecu.virtual_sensor import VirtualSensor
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.bench.closed_loop import run_closed_loop
from rig.sensor.evaluate import LEAD_S, check_duration, scored
from rig.sensor.provenance import training_set
from rig.sensor.set_eval import SetSensorRow, corner_rows, scenario_errors

IN_LOOP_VARIANTS = ("nominal", "noise")
"""The variants an in-loop drive can have: exact sensors, or the production sensor errors."""


def estimates_in_loop(model: str | Path, law: str, params: dict[str, float], road: str, speed_kmh: float,
                      duration_s: float, errors=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, estimates (n, 4), truth (n, 4)) of one closed-loop drive; row k's estimate is the ECU's from row k.

    The guard is off: this is the sensor's accuracy while the law runs on its estimates. With it, a network
    trained on the passive car (the thesis's) would be held at passive-equivalent and never see the law's dampers;
    the shipped sensor trips it on no scenario of these sets (tests/test_domain_guard.py). ``errors``: the
    plant's sensor errors (plant/sensor_errors.py), or None for exact sensors.
    """
    sim = Simulator(make_road(road, length_m=road_length_for(speed_kmh, duration_s)),
                    Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active"),
                    sensor_errors=errors)
    core = EcuCore(VirtualSensor.load(model), law, params, guard=False)
    seen: list[np.ndarray] = []
    inner = core.cycle

    def cycle(signals, faults=NO_FAULT):
        out = inner(signals, faults)
        seen.append(out.estimates_mps)
        return out

    core.cycle = cycle  # type: ignore[method-assign]
    n = round(duration_s * sim.config.output_rate_hz)
    res = run_closed_loop(sim, core, load_contract(), n)
    est = np.full((len(res), 4), np.nan)
    est[:len(seen)] = np.array(seen)  # the last row is measured after the last ECU cycle
    truth = np.column_stack([res[f"zu_dot_{c}"] for c in CORNERS])
    return res["time"], est, truth


def in_loop_on_set(model: str | Path, set_name: str, laws: dict[str, dict[str, float]], duration_s: float = 30.0,
                   progress: Callable[[str], None] | None = None,
                   variants: tuple[str, ...] = ("nominal",)) -> list[SetSensorRow]:
    """Every scenario of ``set_name`` under every law of ``laws`` (law -> parameters), in each of ``variants``
    (:data:`IN_LOOP_VARIANTS`)."""
    from rig.comfort.sets import scenarios

    check_duration(duration_s)
    bad = sorted(set(variants) - set(IN_LOOP_VARIANTS))
    if bad:
        raise ValueError(f"in-loop variant(s) {', '.join(bad)} unknown: use {', '.join(IN_LOOP_VARIANTS)}")
    seen = training_set(model)
    rows = []
    for variant in variants:
        suffix = "" if variant == "nominal" else f" {variant}"
        for law, params in laws.items():
            for k, sc in enumerate(scenarios(set_name)):
                errors = scenario_errors("production", k) if variant == "noise" else None
                t, est, truth = estimates_in_loop(model, law, params, sc.road, sc.speed_kmh, duration_s, errors)
                keep = t >= LEAD_S - 1e-9
                label = f"{sc.road}@{sc.speed_kmh:g}"
                ok = scored(est[keep], label)
                rows += corner_rows(model, set_name, label, truth[keep][ok], est[keep][ok], seen.covers(sc.road),
                                    f"in-loop {law}{suffix}")
                if progress:
                    progress(f"{label} (in the loop, {law}{suffix})")
    return rows


def tuned_laws(mode: str = "comfort", folder: str | Path | None = None) -> dict[str, dict[str, float]]:
    """Every law's tuned parameters of ``mode`` from ``folder`` (``rig tune --out``; default the shipped
    rig/comfort/tuned/)."""
    from rig.comfort.tuned import SHIPPED_TUNED, load_tuned

    tuned = load_tuned(folder or SHIPPED_TUNED)
    return {law: tuned.params(law, mode) for law in tuned.laws}
