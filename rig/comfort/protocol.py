"""The evaluation of a road set: every reference, every tuned law per mode, the oracle and the bound.

Per scenario of the set, in this order: ``passive`` (Table 2.1's linear damper), ``passive-equivalent``
(the same semi-active damper at 0.815 A: every ``*_pe_pct`` change and every limit is against it),
then for each mode ``best-constant`` (its tuned constant current), every law with its setting
tuned for that mode and the virtual sensor in the loop, ``oracle-<law>`` (the mode's proposed law
on the bench truth instead of the sensor) and ``bound`` (:mod:`rig.comfort.bound`). Rows carry
their set, mode, reference and ``in_sample`` flag: the sensor trained on the road, or the
setting tuned on the scenario. Identical runs (a law whose two modes share a setting, a constant
current shared by both modes) are simulated once. Scenarios run in parallel on dask.distributed.

With a sensor-error profile (``rig evaluate-comfort --sensor-errors production``) every run with an ECU in
it reads its sensors through that profile's errors, scenario k of the set with the biases and noise of
seed ``NOISE_SEED + k``: the same errors as the sensor evaluation's ``noise`` variant of that scenario
(rig/sensor/set_eval.py), and the same for every system of the scenario, so their rows stay paired.
The oracle then gets the true wheel velocities but the erroneous IMU; the bound's preview controller
reads no sensor, but the bound may be another run of the scenario, which read them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from ecu.virtual_sensor import SHIPPED_MODEL
from plant.sensor_profiles import EXACT
from rig.comfort.bound import WEIGHT_GRID, bound_rows
from rig.comfort.constant import CURRENTS_A, constant_system
from rig.comfort.evaluate import ComfortRow, score, with_pe_changes
from rig.comfort.limits import MODES
from rig.comfort.preview_lqr import PreviewWeights
from rig.comfort.runs import System, passive_equivalent, simulate
from rig.comfort.sets import EvalScenario
from rig.comfort.tuned import Tuned
from rig.sensor.set_eval import scenario_errors


def thesis_errors(order: Sequence[tuple[str, float]], profile: str) -> dict:
    """(road, speed) -> sensor errors for the thesis path: a thesis scenario gets its position k in the thesis
    set (as ``--set thesis`` and the sensor evaluation number it), any other road or speed a k after them."""
    from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH

    thesis = [(r, v) for r in THESIS_ROADS for v in THESIS_SPEEDS_KMH]
    extra = [sc for sc in order if sc not in thesis]
    return {sc: scenario_errors(profile, thesis.index(sc) if sc in thesis else len(thesis) + extra.index(sc))
            for sc in order}


@dataclass(frozen=True)
class ScenarioRuns:
    """One scenario's rows, and the runs kept for its figures (passive-equivalent and the comfort mode's
    proposed system)."""

    rows: list[ComfortRow]
    kept: dict[str, object]


def _key(s: System) -> tuple:
    return (s.controller, s.oracle, tuple(sorted(s.params.items())), s.plant_passive, s.constant_current_a)


def evaluate_scenario(sc: EvalScenario, tuned: Tuned, model: str | Path = SHIPPED_MODEL,
                      sensor_in_sample: bool = False, modes: Sequence[str] = MODES,
                      preview_grid: Sequence[PreviewWeights] = WEIGHT_GRID, errors=None,
                      errors_name: str = EXACT, cal=None) -> ScenarioRuns:
    """Every system of the protocol on one scenario (runs on a dask worker); ``errors`` the scenario's
    sensor errors (:func:`scenario_errors`), named ``errors_name`` in its rows; ``cal`` the ECU's calibration
    (None: the default)."""
    memo: dict[tuple, tuple[ComfortRow, object]] = {}
    tuned_here = tuned.covers(sc.road, sc.speed_kmh)
    passive_rms: list[float] = []  # the thesis's rms_change_pct is against the first run, the passive one

    def run(system: System, mode: str, sensor: bool) -> ComfortRow:
        key = _key(system)
        if key not in memo:
            res = simulate(system, sc.road, sc.speed_kmh, model, sensor_errors=errors, cal=cal)
            row = replace(score(res, sc.road, sc.speed_kmh, system.name, passive_rms[0] if passive_rms else None,
                                sc.scenario_set), sensor_errors=errors_name)
            passive_rms.append(row.az_rms)
            memo[key] = (row, res)
        row = memo[key][0]
        in_sample = (sensor and sensor_in_sample) or (mode != "all" and tuned_here)
        return replace(row, system=system.name, mode=mode, in_sample=in_sample)

    rows = [run(System("passive", plant_passive=True), "all", False)]
    pe_system = passive_equivalent()
    rows.append(run(pe_system, "all", False))
    pe_row, pe_res = memo[_key(pe_system)]
    rows += [run(constant_system(i), "all", False) for i in CURRENTS_A]  # the Pareto figure's curve
    kept = {"passive-equivalent": pe_res}
    for mode in modes:
        current = tuned.constant_a[mode]
        if current is not None:
            rows.append(run(System("best-constant", constant_current_a=current), mode, False))
        for law in tuned.laws:
            rows.append(run(System(law, law, params=tuned.params(law, mode)), mode, True))
        best = tuned.proposed_law(mode)
        if mode == modes[0]:
            kept["proposed"] = memo[_key(System(best, best, params=tuned.params(best, mode)))][1]
        rows.append(run(System(f"oracle-{best}", best, oracle=True, params=tuned.params(best, mode)), mode, False))
    rows += bound_rows(rows, pe_row, pe_res, passive_rms[0], modes, preview_grid)
    return ScenarioRuns(with_pe_changes(rows), kept)


def evaluate_set(scenarios: Sequence[EvalScenario], tuned: Tuned,
                 model_for: Callable[[str], str | Path] = lambda road: SHIPPED_MODEL,
                 in_sample_for: Callable[[str], bool] = lambda road: False, modes: Sequence[str] = MODES,
                 scheduler: str | None = None, workers: int = 2,
                 progress: Callable[[str], None] | None = None, sensor_errors: str = EXACT,
                 cal=None) -> list[ScenarioRuns]:
    """Every scenario of a set, in the set's order (each scenario one dask task); ``sensor_errors`` a profile
    of plant/sensor_profiles.py or :data:`EXACT`, scenario k drawn as :func:`scenario_errors` says."""
    from dask.distributed import as_completed

    from rig.dist.cluster import dask_client

    with dask_client(scheduler, workers) as client:
        futures = {client.submit(evaluate_scenario, sc, tuned, model_for(sc.road), in_sample_for(sc.road), modes,
                                 errors=scenario_errors(sensor_errors, i), errors_name=sensor_errors, cal=cal,
                                 pure=False): i for i, sc in enumerate(scenarios)}
        out: list[ScenarioRuns | None] = [None] * len(scenarios)
        for fut in as_completed(futures):
            i = futures[fut]
            out[i] = fut.result()
            if progress:
                progress(f"{scenarios[i].road} {scenarios[i].speed_kmh:g} km/h")
    return [r for r in out if r is not None]
