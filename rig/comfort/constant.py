"""The best constant current: the fixed damper setting a car without any control law would ship with.

Why it is a reference: on roads that excite the car above its heave mode a softer damper always
rides softer, so a law's gain over passive may be nothing but a softer average setting. The best
constant current is chosen on the ``tuning`` set, for each mode, as the current with the lowest mean
a_w change against passive-equivalent among the currents that meet the mode's limits on every
tuning scenario; a law has to beat it to show what control adds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from rig.comfort.evaluate import ComfortRow, evaluate_matrix
from rig.comfort.limits import violations
from rig.comfort.runs import System, passive_equivalent, simulate
from rig.comfort.sets import EvalScenario

CURRENTS_A = tuple(round(0.3 + 0.1 * k, 2) for k in range(14))
"""The sweep: 0.3 .. 1.6 A in 0.1 A steps (the damper's whole range)."""


@dataclass(frozen=True)
class ConstantChoice:
    mode: str
    current_a: float | None
    """None: no constant current meets the mode's limits on every scenario."""
    aw_change_pct_mean: float
    meets_limits: bool


def constant_system(current_a: float) -> System:
    return System(f"constant-{current_a:g}A", constant_current_a=current_a)


def sweep(scenarios: Sequence[EvalScenario], currents: Sequence[float] = CURRENTS_A,
          progress: Callable[[str], None] | None = None) -> list[ComfortRow]:
    """Every constant current on every scenario, with passive and passive-equivalent first."""
    pe = passive_equivalent()
    candidates = sorted({*currents, pe.constant_current_a})  # the reference's own current is a candidate too
    systems = [System("passive", plant_passive=True), pe, *(constant_system(i) for i in candidates)]
    return evaluate_matrix(systems, simulate, scenarios=scenarios, progress=progress)


def aw_change_pct(row: ComfortRow, reference: ComfortRow) -> float:
    return 100.0 * (row.a_w / reference.a_w - 1.0)


def choose(rows: Sequence[ComfortRow], mode: str) -> ConstantChoice:
    """The best constant current of ``mode`` on these rows (one scenario's rows next to each other)."""
    refs = {(r.road, r.speed_kmh): r for r in rows if r.system == "passive-equivalent"}
    best: tuple[float, float] | None = None
    for name in dict.fromkeys(r.system for r in rows if r.system.startswith("constant-")):
        sel = [r for r in rows if r.system == name]
        if any(violations(r, refs[(r.road, r.speed_kmh)], mode) for r in sel):
            continue
        change = float(np.mean([aw_change_pct(r, refs[(r.road, r.speed_kmh)]) for r in sel]))
        current = float(name.removeprefix("constant-").removesuffix("A"))
        pe_current = passive_equivalent().constant_current_a
        if abs(current - pe_current) < 5e-7:  # the name rounds to 6 digits: the reference's own current, exactly
            current = pe_current
        if best is None or change < best[1]:
            best = (current, change)
    if best is None:
        return ConstantChoice(mode, None, float("nan"), False)
    return ConstantChoice(mode, best[0], best[1], True)
