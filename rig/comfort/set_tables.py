"""Tables and the Pareto figure of a road set's evaluation (``rig evaluate-comfort --set tuning|held-out``).

Every table shows the road-holding and travel cost beside comfort: a comfort figure without its
price is how the earlier headline flattered itself. Changes are against passive-equivalent, per
scenario, then averaged. The Pareto figure puts ISO 2631 a_w against tyre-load variation (each
relative to passive-equivalent, mean over the scenarios): the constant currents draw the curve a
car without control can reach; a law is worth its complexity where it lies below that curve.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rig.comfort.evaluate import ComfortRow
from rig.comfort.limits import MODES, violations


def _refs(rows: Sequence[ComfortRow]) -> dict[tuple[str, float], ComfortRow]:
    return {(r.road, r.speed_kmh): r for r in rows if r.system == "passive-equivalent"}


def _rel(sel: Sequence[ComfortRow], refs: dict, attr: str) -> float:
    return float(np.mean([getattr(r, attr) / getattr(refs[(r.road, r.speed_kmh)], attr) for r in sel]))


def mode_table(rows: Sequence[ComfortRow], mode: str, proposed: str) -> str:
    """One mode: every system's mean and worst a_w change, the share of the bound's gain it reaches (over
    the scenarios that have a bound, as headline.json's), its costs and on how many scenarios it meets
    the limits."""
    refs = _refs(rows)
    bounded = {(r.road, r.speed_kmh): r.aw_change_pe_pct for r in rows if r.system == "bound" and r.mode == mode}
    bound_mean = float(np.mean(list(bounded.values()))) if bounded else float("nan")
    lines = [f"### {mode.capitalize()} mode (proposed: virtual sensor + {proposed})", "",
             "| system | mean a_w change [%] | worst [%] | share of the bound's gain | tyre-load variation / PE | "
             "lift-offs (PE) | peak compression [mm] | limits met | in-sample runs |",
             "|---|---|---|---|---|---|---|---|---|"]
    names = [n for n in dict.fromkeys(r.system for r in rows if r.mode in (mode, "all"))
             if not n.startswith("constant-")]
    for name in names:
        sel = [r for r in rows if r.system == name and r.mode in (mode, "all")]
        ch = [r.aw_change_pe_pct for r in sel]
        met = sum(not violations(r, refs[(r.road, r.speed_kmh)], mode) for r in sel)
        on_bounded = [r.aw_change_pe_pct for r in sel if (r.road, r.speed_kmh) in bounded]
        share = f"{round(100 * np.mean(on_bounded) / bound_mean):d} %" if on_bounded and bound_mean < 0 else "-"
        label = f"**{name}** (proposed)" if name == proposed else name
        lines.append(f"| {label} | {np.mean(ch):+.1f} | {max(ch):+.1f} | {share} | "
                     f"{_rel(sel, refs, 'tyre_load_rms_rel'):.3f} | "
                     f"{sum(r.tyre_liftoffs for r in sel)} ({sum(r.tyre_liftoffs for r in refs.values())}) | "
                     f"{1000 * max(r.peak_compression_m for r in sel):.1f} | {met}/{len(sel)} | "
                     f"{sum(r.in_sample for r in sel)} |")
    return "\n".join(lines) + "\n"


def scenario_table(rows: Sequence[ComfortRow], mode: str, proposed: str) -> str:
    """Per scenario: the a_w changes of best-constant, proposed, its oracle and the bound, and the bound's source."""
    pick = {(r.road, r.speed_kmh, r.system): r for r in rows if r.mode in (mode, "all")}
    lines = [f"#### {mode.capitalize()} mode, per scenario (a_w change against passive-equivalent [%])", "",
             "| road | speed [km/h] | PE a_w [m/s^2] | best-constant | proposed | oracle | bound | bound is | "
             "proposed meets limits |", "|---|---|---|---|---|---|---|---|---|"]
    refs = _refs(rows)
    for road, speed in dict.fromkeys((r.road, r.speed_kmh) for r in rows):
        def ch(name: str, road: str = road, speed: float = speed) -> str:
            r = pick.get((road, speed, name))
            return "-" if r is None else f"{r.aw_change_pe_pct:+.1f}"
        b = pick.get((road, speed, "bound"))
        pro = pick[(road, speed, proposed)]
        broken = violations(pro, refs[(road, speed)], mode)
        lines.append(f"| {road} | {speed:g} | {refs[(road, speed)].a_w:.3f} | {ch('best-constant')} | {ch(proposed)} "
                     f"| {ch('oracle-' + proposed)} | {ch('bound')} | {b.source if b else 'none meets the limits'} | "
                     f"{'yes' if not broken else 'no: ' + '; '.join(broken)} |")
    return "\n".join(lines) + "\n"


def set_markdown(rows: Sequence[ComfortRow], proposed: dict[str, str]) -> str:
    return "\n".join(mode_table(rows, m, proposed[m]) + "\n" + scenario_table(rows, m, proposed[m]) for m in MODES)


def legend_labels(points: dict[str, tuple[float, float] | None]) -> dict[str, str]:
    """Each law's legend label; a law drawn exactly on an earlier law's point says so ("hybrid (= skyhook-linear)"),
    since its marker is hidden under that one (laws that are the same law at their tuned settings)."""
    first: dict[tuple[float, float], str] = {}
    out = {}
    for law, p in points.items():
        key = None if p is None else (round(p[0], 9), round(p[1], 9))
        same = first.setdefault(key, law) if key is not None else law
        out[law] = law if same == law else f"{law} (= {same})"
    return out


def proposed_label_offset(mode: str, x_fraction: float) -> tuple[tuple[int, int], str]:
    """Where the Pareto figure writes "proposed (MODE)": (offset in points, horizontal alignment).

    Comfort below right; balanced below left, clear of the constant-current labels near (1, 1), unless
    its point lies in the left fifth of the axes (``x_fraction`` of the x range), where a right-aligned label
    would run past the axes' edge into the tick labels: then further below right."""
    if mode != "comfort" and x_fraction > 0.2:
        return (-10, -14), "right"
    return (8, -12 if mode == "comfort" else -24), "left"


def plot_pareto(rows: Sequence[ComfortRow], proposed: dict[str, str], path: Path, title: str) -> Path:
    """a_w against tyre-load variation, both relative to passive-equivalent, mean over the set's scenarios."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from common.atomic_io import atomic_path

    refs = _refs(rows)

    def point(name: str, mode: str) -> tuple[float, float] | None:
        sel = [r for r in rows if r.system == name and r.mode in (mode, "all")]
        return (_rel(sel, refs, "tyre_load_rms_rel"), _rel(sel, refs, "a_w")) if sel else None

    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    consts = sorted({r.system for r in rows if r.system.startswith("constant-")},
                    key=lambda n: float(n.removeprefix("constant-").removesuffix("A")))
    if consts:
        pts = np.array([point(n, "all") for n in consts])
        ax.plot(pts[:, 0], pts[:, 1], "-o", color="0.55", ms=3, lw=1.2, label="constant currents")
        for n, (x, y) in zip(consts, pts, strict=True):
            if n in (consts[0], consts[-1]) or n == "constant-0.8A":
                ax.annotate(n.removeprefix("constant-"), (x, y), fontsize=7, color="0.4", xytext=(4, 2),
                            textcoords="offset points")
    ax.plot([1.0], [1.0], "ks", label="passive-equivalent")
    laws = [n for n in dict.fromkeys(r.system for r in rows if r.mode in MODES)
            if n not in ("best-constant", "bound") and not n.startswith("oracle-")]
    colours = dict(zip(laws, plt.cm.tab10.colors, strict=False))
    labels = legend_labels({law: point(law, "comfort") for law in laws})
    for mode, marker in (("comfort", "o"), ("balanced", "^")):
        for law in laws:
            p = point(law, mode)
            if p:
                ax.plot(*p, marker, color=colours[law], mfc=colours[law] if mode == "comfort" else "none", ms=8,
                        label=labels[law] if mode == "comfort" else None)
        for name, style in ((f"oracle-{proposed[mode]}", "X"), ("bound", "*")):
            p = point(name, mode)
            if p:
                ax.plot(*p, style, color="k", mfc="k" if mode == "comfort" else "none", ms=12 if style == "*" else 9,
                        label=f"{name.split('-')[0]} ({mode})")
    x0, x1 = ax.get_xlim()  # the limits every point has set: a label must stay inside them
    for mode in MODES:
        p = point(proposed[mode], mode)
        if p:
            xytext, ha = proposed_label_offset(mode, (p[0] - x0) / (x1 - x0))
            ax.annotate(f"proposed ({mode})", p, fontsize=7, xytext=xytext, ha=ha, textcoords="offset points",
                        arrowprops={"arrowstyle": "-", "color": "0.4", "lw": 0.6})
    ax.axhline(1.0, color="0.85", lw=0.8, zorder=0)
    ax.axvline(1.0, color="0.85", lw=0.8, zorder=0)
    ax.set_xlabel("tyre-load variation / passive-equivalent (mean over scenarios)")
    ax.set_ylabel("ISO 2631 a_w / passive-equivalent (mean over scenarios)")
    ax.set_title(f"{title}: filled = comfort mode, hollow = balanced mode")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path
