"""The protocol's two other references for the thesis set: ``best-constant`` and ``bound``, per mode.

Why: the thesis's own tables compare against the linear passive damper only; every comfort table
of the rig also shows what a fixed damper setting and the best found semi-active run reach on the
same scenarios, so a gain can be read against both. The best constant is the one tuned on the
``tuning`` set (``rig/comfort/tuned/``): at the passive-equivalent current, as it is, its run is
the passive-equivalent run itself (the same current, the same numbers). The bound is
:mod:`rig.comfort.bound`'s: the preview controller's weightings and every semi-active run of the
scenario, the lowest a_w within each mode's limits.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

from plant.sim_result import SimResult
from rig.comfort.bound import WEIGHT_GRID, bound_rows
from rig.comfort.evaluate import ComfortRow, score, with_pe_changes
from rig.comfort.limits import MODES
from rig.comfort.runs import System, passive_equivalent, simulate
from rig.comfort.tuned import Tuned


def add_references(rows: Sequence[ComfortRow], pe_runs: dict[tuple[str, float], SimResult], tuned: Tuned,
                   progress: Callable[[str], None] | None = None, grid=WEIGHT_GRID) -> list[ComfortRow]:
    """``rows`` with, per scenario, a ``best-constant`` and a ``bound`` row for each mode."""
    out: list[ComfortRow] = []
    pe_current = passive_equivalent().constant_current_a
    for road, speed in dict.fromkeys((r.road, r.speed_kmh) for r in rows):
        here = [r for r in rows if (r.road, r.speed_kmh) == (road, speed)]
        pe = next(r for r in here if r.system == "passive-equivalent")
        passive_rms = next(r.az_rms for r in here if r.system == "passive")
        extra = []
        for mode in MODES:
            current = tuned.constant_a[mode]
            if current is None:
                continue
            if current == pe_current:
                extra.append(replace(pe, system="best-constant", mode=mode))
            else:
                res = simulate(System("best-constant", constant_current_a=current), road, speed)
                extra.append(replace(score(res, road, speed, "best-constant", passive_rms, pe.scenario_set),
                                     mode=mode))
        extra += bound_rows(here + extra, pe, pe_runs[(road, speed)], passive_rms, MODES, grid)
        out += with_pe_changes(here + extra)
        if progress:
            progress(f"{road} {speed:g} references")
    return out
