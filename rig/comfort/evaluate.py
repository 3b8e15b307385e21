"""The ride-comfort evaluation (thesis ch. 4, Tables 4.2-4.5) and more: every system, every road and speed.

One row per road, speed and system: min, max and RMS of ``az_cog`` and the %
change of RMS against passive (the thesis's columns), ISO 2631-1 Wk-weighted RMS,
VDV, MTVV and crest factor, the road-holding cost (RMS dynamic tyre load over
static load, worst corner) and RMS and peak suspension travel.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from dbc.vocabulary import CORNERS
from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH
from plant.sim_result import SimResult
from rig.comfort.metrics import comfort_metrics, percent_change, rms
from rig.comfort.runs import LEAD_S, System
from rig.comfort.sets import EvalScenario

ROAD_TITLES = {"parallel": "Parallel corrugations", "angled": "Angled corrugations", "cleats": "Cleats",
               "fatigue": "Fatigue surface"}
THESIS_CHANGE = {("parallel", 10): -5.6, ("parallel", 20): -16.5, ("parallel", 25): -12.9,
                 ("angled", 10): -2.3, ("angled", 20): -24.7, ("angled", 25): -7.1,
                 ("cleats", 10): -7.3, ("cleats", 20): -8.8, ("cleats", 25): -3.4,
                 ("fatigue", 10): -8.9, ("fatigue", 20): -8.6, ("fatigue", 25): -7.5}


@dataclass(frozen=True, kw_only=True)
class ComfortRow:
    """One road, speed and system: the comfort metrics of its evaluation window and what they cost.

    Accelerations in m/s^2 (VDV in m/s^1.75), travel in m, tyre-load variation as the worst corner's
    RMS of the load change over its mean load, ``rms_change_pct`` against the passive run's RMS.
    """

    road: str
    speed_kmh: float
    system: str
    az_min: float
    az_max: float
    az_rms: float
    rms_change_pct: float
    a_w: float
    vdv: float
    mtvv: float
    crest_factor: float
    tyre_load_rms_rel: float
    travel_rms_m: float
    travel_peak_m: float
    peak_compression_m: float = 0.0
    """Largest suspension compression of any corner (bump stop at the vehicle's bump clearance, 80 mm)."""
    tyre_liftoffs: int = 0
    """Times a tyre left the road in the window (contact 1 -> 0), all corners."""
    scenario_set: str = "thesis"
    rms_change_pe_pct: float = float("nan")
    """RMS az change against the passive-equivalent reference (the same damper at 0.815 A) [%]."""
    aw_change_pe_pct: float = float("nan")
    """ISO 2631 a_w change against passive-equivalent [%] (the headline's measure)."""
    mode: str = "all"
    """The operating mode whose tuning and limits the row belongs to; ``all`` for the references."""
    reference: str = "passive-equivalent"
    """What the ``*_pe_pct`` changes and the mode's limits are taken against."""
    in_sample: bool = False
    """True if the row's sensor was trained on this road or its law tuned on this scenario."""
    source: str = ""
    """For a ``bound`` row: the run it is (the preview controller's weights, or another system)."""
    sensor_errors: str = "exact"
    """The sensor-error profile of the run's sensor channels (plant/sensor_profiles.py), or ``exact``; only an
    ECU reads them, so the plant-only references are the same runs either way."""


def score(result: SimResult, road: str, speed: float, system: str, passive_rms: float | None,
          scenario_set: str = "thesis") -> ComfortRow:
    """Metrics of the evaluation window (after the lead) of one run."""
    w = result.window(LEAD_S + 1e-6)
    m = comfort_metrics(w["az_cog"], result.sample_rate_hz)
    load = [rms(w[f"tyre_force_{c}"] - w[f"tyre_force_{c}"].mean()) / w[f"tyre_force_{c}"].mean()
            for c in CORNERS]
    travel = np.concatenate([w[f"susp_travel_{c}"] for c in CORNERS])
    change = percent_change(m.az_rms, passive_rms) if passive_rms else 0.0
    return ComfortRow(road=road, speed_kmh=speed, system=system, az_min=m.az_min, az_max=m.az_max,
                      az_rms=m.az_rms, rms_change_pct=change, a_w=m.a_w, vdv=m.vdv, mtvv=m.mtvv,
                      crest_factor=m.crest_factor, tyre_load_rms_rel=float(max(load)), travel_rms_m=rms(travel),
                      travel_peak_m=float(np.max(np.abs(travel))), peak_compression_m=float(max(travel.max(), 0.0)),
                      tyre_liftoffs=sum(int(np.sum(np.diff(w[f"tyre_contact_{c}"]) < -0.5)) for c in CORNERS),
                      scenario_set=scenario_set)


def evaluate_matrix(systems: Sequence[System], run: Callable[[System, str, float], SimResult],
                    roads: Sequence[str] = THESIS_ROADS, speeds: Sequence[float] = THESIS_SPEEDS_KMH,
                    progress: Callable[[str], None] | None = None,
                    keep: Callable[[str, float, str, SimResult], None] | None = None,
                    scenarios: Sequence[EvalScenario] | None = None) -> list[ComfortRow]:
    """Score every system on every scenario (default: every road at every speed, the thesis set);
    the first system must be the passive reference."""
    todo = scenarios if scenarios is not None else [EvalScenario(r, v, "thesis") for r in roads for v in speeds]
    rows: list[ComfortRow] = []
    for sc in todo:
        passive_rms = None
        here: list[ComfortRow] = []
        for s in systems:
            res = run(s, sc.road, sc.speed_kmh)
            row = score(res, sc.road, sc.speed_kmh, s.name, passive_rms, sc.scenario_set)
            if passive_rms is None:
                passive_rms = row.az_rms
            here.append(row)
            if keep:
                keep(sc.road, sc.speed_kmh, s.name, res)
            if progress:
                progress(f"{sc.road} {sc.speed_kmh:g} {s.name}")
        rows += with_pe_changes(here)
    return rows


def with_pe_changes(here: Sequence[ComfortRow]) -> list[ComfortRow]:
    """One scenario's rows with their RMS and a_w changes against its passive-equivalent row."""
    pe = next((r for r in here if r.system == "passive-equivalent"), None)
    if pe is None:
        return list(here)
    return [replace(r, rms_change_pe_pct=percent_change(r.az_rms, pe.az_rms), aw_change_pe_pct=percent_change(
        r.a_w, pe.a_w)) for r in here]


def write_csv(rows: Sequence[ComfortRow], path: Path) -> None:
    """comfort.csv: every field of every row, plus ``set`` (the road set, the name the protocol uses;
    ``scenario_set`` is the same value under its older name)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[*asdict(rows[0]), "set"])
    w.writeheader()
    for r in rows:
        w.writerow({**{k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in asdict(r).items()},
                    "set": r.scenario_set})
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())


def thesis_tables(rows: Sequence[ComfortRow], proposed: str = "proposed") -> str:
    """Tables 4.2-4.5 layout: per road and speed, reference and proposed min/max/RMS and the % change."""
    out = []
    for road in dict.fromkeys(r.road for r in rows):
        out += [f"### {ROAD_TITLES.get(road, road)}", "",
                "| speed [km/h] | ref min az | ref max az | ref RMS az | prop min az | prop max az | prop RMS az | "
                "% change RMS | thesis % |", "|---|---|---|---|---|---|---|---|---|"]
        for speed in dict.fromkeys(r.speed_kmh for r in rows if r.road == road):
            ref = next(r for r in rows if r.road == road and r.speed_kmh == speed and r.system == "passive")
            pro = next((r for r in rows if r.road == road and r.speed_kmh == speed and r.system == proposed), None)
            if pro is None:
                continue
            th = THESIS_CHANGE.get((road, int(speed)))
            out.append(f"| {speed:g} | {ref.az_min:.3f} | {ref.az_max:.3f} | {ref.az_rms:.3f} | {pro.az_min:.3f} | "
                       f"{pro.az_max:.3f} | {pro.az_rms:.3f} | {pro.rms_change_pct:+.1f} | "
                       f"{'' if th is None else f'{th:+.1f}'} |")
        out.append("")
    return "\n".join(out)


def _limits_met(sel: Sequence[ComfortRow], refs: dict[tuple[str, float], ComfortRow], mode: str) -> str:
    """``k/n``: on how many scenarios a system meets ``mode``'s limits against passive-equivalent."""
    from rig.comfort.limits import violations

    met = sum(not violations(r, refs[(r.road, r.speed_kmh)], mode) for r in sel if (r.road, r.speed_kmh) in refs)
    return f"{met}/{len(sel)}" if refs else "-"


def systems_table(rows: Sequence[ComfortRow]) -> str:
    """Every system: mean and worst RMS change, ISO a_w, road-holding cost (means over the scenarios), and
    on how many scenarios it meets each mode's limits (when passive-equivalent was run)."""
    refs = {(r.road, r.speed_kmh): r for r in rows if r.system == "passive-equivalent"}
    lines = ["### All systems (means over the evaluated scenarios)", "",
             "| system | mean % change RMS az | worst % change | mean a_w [m/s^2] | mean VDV | "
             "mean tyre-load variation | tyre lift-offs | mean RMS travel [mm] | peak compression [mm] | "
             "comfort limits met | balanced limits met |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for system, mode in dict.fromkeys((r.system, r.mode) for r in rows):
        sel = [r for r in rows if r.system == system and r.mode == mode]
        name = system if mode == "all" else f"{system} ({mode} mode)"
        ch = [r.rms_change_pct for r in sel]
        lines.append(f"| {name} | {np.mean(ch):+.1f} | {max(ch):+.1f} | {np.mean([r.a_w for r in sel]):.3f} | "
                     f"{np.mean([r.vdv for r in sel]):.3f} | {np.mean([r.tyre_load_rms_rel for r in sel]):.3f} | "
                     f"{sum(r.tyre_liftoffs for r in sel)} | {1000 * np.mean([r.travel_rms_m for r in sel]):.1f} | "
                     f"{1000 * max(r.peak_compression_m for r in sel):.1f} | {_limits_met(sel, refs, 'comfort')} | "
                     f"{_limits_met(sel, refs, 'balanced')} |")
    return "\n".join(lines) + "\n"


def goals(rows: Sequence[ComfortRow], proposed: str = "proposed", oracle: str = "oracle-skyhook") -> str:
    """The issue's goals on this run: mean reduction, no scenario worse, the cost of the virtual sensor."""
    pro = [r for r in rows if r.system == proposed]
    if not pro:
        return ""
    ch = [r.rms_change_pct for r in pro]
    lines = ["### Goals", "",
             f"- proposed system, mean RMS az change over {len(pro)} scenarios: {np.mean(ch):+.1f} % "
             f"(goal: -15 % or better); worst scenario {max(ch):+.1f} % (goal: no scenario worse than passive)"]
    gaps = []
    for r in pro:
        o = next((x for x in rows if x.system == oracle and x.road == r.road and x.speed_kmh == r.speed_kmh), None)
        if o is not None:
            gaps.append(100.0 * (r.az_rms / o.az_rms - 1.0))
    if gaps:
        lines.append(f"- virtual sensor against the oracle (truth) skyhook, RMS az: mean {np.mean(gaps):+.1f} %, "
                     f"worst {max(gaps):+.1f} % (goal: within 5 % on every scenario)")
    ref = [r for r in rows if r.system == "passive"]
    lines.append(f"- road-holding cost: mean tyre-load variation {np.mean([r.tyre_load_rms_rel for r in ref]):.3f} "
                 f"(passive) -> {np.mean([r.tyre_load_rms_rel for r in pro]):.3f}; RMS suspension travel "
                 f"{1000 * np.mean([r.travel_rms_m for r in ref]):.1f} -> "
                 f"{1000 * np.mean([r.travel_rms_m for r in pro]):.1f} mm")
    return "\n".join(lines) + "\n"
