"""``headline.json``: the evaluation's result in one object, written beside ``comfort.csv``.

Why one file: the report's summary and the README's headline are generated from it, so neither
can quote a number the protocol did not measure. Its keys are fixed (``rig evaluate-comfort --set
held-out --out DIR`` writes it; tests check the keys):

    {"set", "scenarios", "reference": "passive-equivalent", "in_sample_runs",
     "modes": {"comfort": M, "balanced": M}, "sensor_errors", "law_bias_time_s"}

with, per mode, M = {"law", "aw_change_pct_mean", "aw_change_pct_worst", "limits_met",
"best_constant_aw_change_pct_mean", "bound_aw_change_pct_mean", "fraction_of_bound_gain",
"oracle_gap_pct_max"}: a_w changes in % against passive-equivalent, over the set's scenarios;
``limits_met`` true only if the proposed system meets the mode's limits on every scenario;
``bound_aw_change_pct_mean`` and ``fraction_of_bound_gain`` (the proposed system's mean gain over
the bound's) over the scenarios that have a bound (one where no run meets the limits has none);
the oracle gap in % of the oracle's a_w, worst scenario. A figure that cannot
be computed (no constant current meets the limits; no scenario has a bound) is null.
``sensor_errors`` names the sensor-error profile the ECU read its sensors through (``exact``: none);
``law_bias_time_s`` the ECU's DC blocker before the law's heave integrator (``EcuCalibration``; 0: none).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common.atomic_io import atomic_path
from rig.comfort.evaluate import ComfortRow
from rig.comfort.limits import MODES, violations

KEYS = ("set", "scenarios", "reference", "in_sample_runs", "modes", "sensor_errors", "law_bias_time_s")
MODE_KEYS = ("law", "aw_change_pct_mean", "aw_change_pct_worst", "limits_met", "best_constant_aw_change_pct_mean",
             "bound_aw_change_pct_mean", "fraction_of_bound_gain", "oracle_gap_pct_max")


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _mean(rows: Sequence[ComfortRow]) -> float:
    return float(np.mean([r.aw_change_pe_pct for r in rows])) if rows else math.nan


def mode_summary(rows: Sequence[ComfortRow], mode: str, law: str) -> dict:
    """M of one mode, from one set's rows."""
    scen = list(dict.fromkeys((r.road, r.speed_kmh) for r in rows))
    pick = {(r.road, r.speed_kmh, r.system): r for r in rows if r.mode in (mode, "all")}
    pro = [pick[(*s, law)] for s in scen]
    refs = [pick[(*s, "passive-equivalent")] for s in scen]
    const = [pick[(*s, "best-constant")] for s in scen if (*s, "best-constant") in pick]
    with_bound = [s for s in scen if (*s, "bound") in pick]
    bound = [pick[(*s, "bound")] for s in with_bound]
    pro_b = [pick[(*s, law)] for s in with_bound]
    oracle = [100.0 * (pick[(*s, law)].a_w / pick[(*s, f"oracle-{law}")].a_w - 1.0) for s in scen
              if (*s, f"oracle-{law}") in pick]
    bound_mean = _mean(bound)
    fraction = _mean(pro_b) / bound_mean if bound and bound_mean < 0 else math.nan
    return {"law": law, "aw_change_pct_mean": _finite(_mean(pro)),
            "aw_change_pct_worst": _finite(max(r.aw_change_pe_pct for r in pro)),
            "limits_met": all(not violations(p, r, mode) for p, r in zip(pro, refs, strict=True)),
            "best_constant_aw_change_pct_mean": _finite(_mean(const)) if len(const) == len(scen) else None,
            "bound_aw_change_pct_mean": _finite(bound_mean),
            "fraction_of_bound_gain": _finite(fraction),
            "oracle_gap_pct_max": _finite(max(oracle)) if oracle else None}


def headline(rows: Sequence[ComfortRow], set_name: str, laws: dict[str, str], law_bias_time_s: float = 0.0) -> dict:
    """The headline object of one set's rows; ``laws`` names the proposed law of each mode, ``law_bias_time_s``
    the ECU calibration's DC blocker they ran with."""
    errors = sorted({r.sensor_errors for r in rows})
    if len(errors) != 1:
        raise ValueError(f"one headline is one sensor-error profile; these rows have {', '.join(errors)}")
    return {"set": set_name, "scenarios": len(dict.fromkeys((r.road, r.speed_kmh) for r in rows)),
            "reference": "passive-equivalent", "in_sample_runs": sum(r.in_sample for r in rows),
            "modes": {mode: mode_summary(rows, mode, laws[mode]) for mode in MODES}, "sensor_errors": errors[0],
            "law_bias_time_s": float(law_bias_time_s)}


def write_headline(doc: dict, path: Path) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")


def read_headline(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def headline_text(doc: dict) -> str:
    """The headline as Markdown bullets (the report's summary, the README's headline)."""
    errors = doc.get("sensor_errors", "exact")
    with_errors = "" if errors == "exact" else f", the ECU's sensors with the **{errors}** sensor errors"
    if doc.get("law_bias_time_s", 0.0) > 0:
        with_errors += f", the law's DC blocker at {doc['law_bias_time_s']:g} s"
    lines = [f"On the **{doc['set']}** set ({doc['scenarios']} scenarios){with_errors}, against passive-equivalent; "
             f"in-sample runs: {doc['in_sample_runs']}.", ""]
    for mode, m in doc["modes"].items():
        def pct(v):
            return "n/a" if v is None else f"{v:+.1f} %"
        frac = "n/a" if m["fraction_of_bound_gain"] is None else f"{100 * m['fraction_of_bound_gain']:.1f} %"
        lines.append(f"- **{mode} mode**, proposed = virtual sensor + {m['law']}: mean a_w change "
                     f"{pct(m['aw_change_pct_mean'])}, worst scenario {pct(m['aw_change_pct_worst'])}, limits "
                     f"{'met on every scenario' if m['limits_met'] else 'NOT met on every scenario'}; best constant "
                     f"{pct(m['best_constant_aw_change_pct_mean'])}; bound {pct(m['bound_aw_change_pct_mean'])} "
                     f"(proposed reaches {frac} of its gain); worst gap to the oracle {pct(m['oracle_gap_pct_max'])}")
    return "\n".join(lines) + "\n"
