"""The ``bound`` reference: the best a semi-active damper was found to do on a scenario, under a mode's limits.

Why: a law's gain over passive-equivalent means little until it is set against what was
achievable. The bound of one scenario and mode is the lowest ISO 2631 a_w among runs that meet
the mode's limits: the clipped-optimal preview controller (:mod:`rig.comfort.preview_lqr`, full
truth state and the road under each tyre 0.6 s ahead, no sensor, no bus) over a grid of its cost
weights, chosen per scenario (it knows the road it is on), and every other run of the same
scenario, since each is a current sequence the same damper produced on the same road. So no run
of the evaluation that meets the limits beats the bound; where one equals it, the preview
controller did not find better, and the row's ``source`` says so. It is an achievable reference found by search,
not a proven optimum: a better optimiser could lower it, which would lower every fraction of it.

The preview controller drives the plant in-process with exact truth (``rig.comfort.runs``'s
bus quantisation does not apply: nothing goes over a bus). Road heights ahead come from the
passive-equivalent run of the same scenario: on a straight line at constant speed each tyre
meets the same road at the same time in every run.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from dbc.vocabulary import CORNERS
from plant.layout import CH
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sim_result import SimResult
from plant.simulator import Simulator
from plant.vehicle_params import VehicleParams
from rig.comfort.limits import violations
from rig.comfort.preview_lqr import PreviewWeights, body_states, clip_to_damper, corner_rows, preview_gain

WEIGHT_GRID = tuple(PreviewWeights(tyre_per_m2=t, travel_per_m2=1.0e3, force_per_n2=f, preview_s=0.6)
                    for f in (1.0e-6, 3.0e-6, 1.0e-5) for t in (0.0, 3.0e4, 3.0e5))
"""Cost weights tried per scenario: force 1e-6..1e-5 per N^2, tyre deflection 0..3e5 per m^2, 0.6 s of preview.
(On ISO C at 30 km/h: no preview -14 % a_w, 0.3 s -25 %, 0.6 s -26 %; force weights below 1e-6 lose.)"""




def _cols(prefix: str) -> list[int]:
    return [CH[f"{prefix}_{c}"] for c in CORNERS]


def road_ahead(reference: SimResult) -> np.ndarray:
    """Road height under each tyre per output period [m] (n x 4), relative to the first period."""
    h = np.column_stack([reference[f"road_height_{c}"] for c in CORNERS])
    return h - h[0]


def run_preview(road_spec: str, speed_kmh: float, duration_s: float, heights: np.ndarray,
                weights: PreviewWeights, vehicle: VehicleParams | None = None) -> SimResult:
    """One run of the clipped-optimal preview controller (currents from truth, every output period)."""
    vp = vehicle or VehicleParams()
    road = make_road(road_spec, length_m=road_length_for(speed_kmh, duration_s))
    sim = Simulator(road, Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active"),
                    vehicle=vp)
    dt = sim.config.dt_output_s
    K, n_prev = preview_gain(vp, weights, dt)
    T = corner_rows(vp)
    dm = vp.damper
    soft = np.array([dm.soft_front_nspm] * 2 + [dm.soft_rear_nspm] * 2)
    hard = np.array([dm.hard_front_nspm] * 2 + [dm.hard_rear_nspm] * 2)
    n_steps = round(duration_s * sim.config.output_rate_hz)
    last = heights[min(n_steps, len(heights)) - 1]
    padded = np.vstack([heights[:n_steps], np.tile(last, (n_prev + 1, 1))])  # the road ahead of the end: as it was
    zu_i, tr_i, zud_i, zsd_i = _cols("zu"), _cols("susp_travel"), _cols("zu_dot"), _cols("zs_dot")
    rows = [sim.step(np.full(4, sim.fail_safe_current_a))]
    zu0, tr0 = rows[0][zu_i], rows[0][tr_i]
    for k in range(n_steps - 1):
        row = rows[-1]
        x = body_states(row[zu_i] - zu0, row[tr_i] - tr0, row[zud_i], row[zsd_i], T)
        xa = np.concatenate([x, padded[k:k + n_prev + 1].ravel()])
        force = -K @ xa
        coef = clip_to_damper(force, row[zud_i] - row[zsd_i], soft, hard, dm.knee_velocity_mps, dm.knee_slope_ratio)
        s = ((coef - soft) / (hard - soft)) ** (1.0 / dm.current_exponent)
        rows.append(sim.step(dm.current_min_a + s * (dm.current_max_a - dm.current_min_a)))
    return SimResult.from_rows(np.array(rows), dt, sim.describe())


def choose_bound(candidates: Iterable, reference, mode: str):
    """The candidate row with the lowest a_w among those meeting ``mode``'s limits against ``reference``.

    None when no candidate meets them (then the scenario has no bound in this mode)."""
    feasible = [c for c in candidates if not violations(c, reference, mode)]
    return min(feasible, key=lambda c: c.a_w) if feasible else None


def preview_candidates(road: str, speed_kmh: float, duration_s: float, reference: SimResult,
                       grid: Sequence[PreviewWeights] = WEIGHT_GRID) -> list[tuple[PreviewWeights, SimResult]]:
    """The preview controller at every weight of ``grid`` on one scenario."""
    heights = road_ahead(reference)
    return [(w, run_preview(road, speed_kmh, duration_s, heights, w)) for w in grid]


def bound_rows(candidates: Sequence, reference_row, reference_run: SimResult, passive_rms: float,
               modes: Sequence[str], grid: Sequence[PreviewWeights] = WEIGHT_GRID) -> list:
    """One ``bound`` row per mode for one scenario: the preview controller at every weighting of ``grid``
    joins ``candidates`` (the scenario's rows; the linear passive damper is other hardware and left out)."""
    from dataclasses import replace

    from rig.comfort.evaluate import score
    from rig.comfort.runs import LEAD_S, WINDOW_S

    road, speed, scenario_set = reference_row.road, reference_row.speed_kmh, reference_row.scenario_set
    previews = [replace(score(res, road, speed, f"preview tyre {w.tyre_per_m2:g} force {w.force_per_n2:g}",
                              passive_rms, scenario_set), mode="all",
                        sensor_errors=reference_row.sensor_errors)  # the scenario's label: one per headline
                for w, res in preview_candidates(road, speed, LEAD_S + WINDOW_S, reference_run, grid)]
    pool = [r for r in candidates if r.system != "passive"] + previews
    out = []
    for mode in modes:
        chosen = choose_bound(pool, reference_row, mode)
        if chosen is not None:
            source = chosen.system + (f" ({chosen.mode} mode)" if chosen.mode != "all" else "")
            out.append(replace(chosen, system="bound", mode=mode, source=source))  # in-sample if its run is
    return out
