"""The comfort commands of ``rig``: evaluate-comfort (thesis ch. 4 and more)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.atomic_io import atomic_path
from common.cli import positive_float
from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH
from rig.comfort.limits import MODES
from rig.comfort.sets import SET_NAMES


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ecu.controllers import load_controller_params
    from rig.comfort.evaluate import evaluate_matrix, goals, systems_table, thesis_tables, write_csv
    from rig.comfort.plots import plot_road
    from rig.comfort.runs import default_systems, passive_equivalent, simulate
    from rig.comfort.sets import scenarios

    systems = default_systems(load_controller_params(args.params, "skyhook-linear"))  # a bad file fails first
    systems = [systems[0], passive_equivalent(), *systems[1:]]  # both references first
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    roads = [args.road] if args.road else list(THESIS_ROADS)
    speeds = [args.speed] if args.speed is not None else list(THESIS_SPEEDS_KMH)
    chosen = None
    if args.set != "thesis":
        if args.road or args.speed is not None:
            args.parser.error("--set names its own roads and speeds: give --set or --road/--speed, not both")
        chosen = list(scenarios(args.set))
    if args.systems:
        wanted = set(args.systems) | {"passive", "passive-equivalent"}
        systems = [s for s in systems if s.name in wanted]
    runner = simulate
    if args.over_bus:
        from rig.comfort.over_bus import simulate_over_bus
        runner = simulate_over_bus
    kept: dict[str, dict] = {}

    def keep(road, speed, system, res) -> None:
        if system in ("passive", "proposed"):
            kept.setdefault(road, {})[(speed, system)] = res

    n_scen = len(chosen) if chosen is not None else len(roads) * len(speeds)
    bar = tqdm(total=n_scen * len(systems), unit="run", disable=not sys.stderr.isatty())
    try:
        rows = evaluate_matrix(systems, runner, roads, speeds, progress=lambda _s: bar.update(1), keep=keep,
                               scenarios=chosen)
    finally:
        bar.close()
    write_csv(rows, out / "comfort.csv")
    md = (thesis_tables(rows) + "\n" if chosen is None or args.set == "thesis" else "") + systems_table(rows) + "\n" \
        + goals(rows)
    with atomic_path(out / "comfort.md") as tmp:
        tmp.write_text(md)
    for road, runs in kept.items():
        plot_road(road, runs, out)
    print(md)
    print(f"wrote {out / 'comfort.csv'}, {out / 'comfort.md'} and {2 * len(kept)} figures")
    return 0


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got '{text}'") from None


def _cmd_tune_constant(args: argparse.Namespace, scenarios) -> int:
    """``rig tune --law constant``: the best constant current per mode on the set, under its limits."""
    import dataclasses
    import json

    from rig.comfort.constant import choose, sweep
    from rig.comfort.evaluate import write_csv

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = sweep(scenarios, progress=lambda s: print(f"rig tune: {s}", file=sys.stderr, flush=True)
                 if not sys.stderr.isatty() else None)
    write_csv(rows, out / "constant_sweep.csv")
    choices = {mode: dataclasses.asdict(choose(rows, mode)) for mode in args.mode}
    doc = {"law": "constant", "set": args.set, "scenarios": len(scenarios), "reference": "passive-equivalent",
           "modes": choices}
    with atomic_path(out / "best_constant.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
    for mode, c in choices.items():
        what = (f"{c['current_a']:g} A, mean a_w change {c['aw_change_pct_mean']:+.1f} % against passive-equivalent"
                if c["meets_limits"] else "no constant current meets the limits on every scenario")
        print(f"best constant current, {mode} mode, {args.set} set ({len(scenarios)} scenarios): {what}")
    print(f"wrote {out / 'constant_sweep.csv'} and {out / 'best_constant.json'}")
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rig.comfort.tuning import DEFAULT_GRID, grid, summarize, tune

    settings = grid(args.alpha or DEFAULT_GRID["alpha"], args.d_min or DEFAULT_GRID["d_min"],
                    args.d_max or DEFAULT_GRID["d_max"])
    roads = [args.road] if args.road else list(THESIS_ROADS)
    speeds = [args.speed] if args.speed is not None else list(THESIS_SPEEDS_KMH)
    pairs = None
    if args.set == "held-out":
        args.parser.error("--set held-out is the headline's set: tuning on it would make every held-out figure "
                          "in-sample; tune on --set tuning")
    if args.set != "thesis":
        if args.road or args.speed is not None:
            args.parser.error("--set names its own roads and speeds: give --set or --road/--speed, not both")
        from rig.comfort.sets import scenarios
        pairs = [(s.road, s.speed_kmh) for s in scenarios(args.set)]
    if args.law == "constant":
        from rig.comfort.sets import scenarios as set_scenarios
        return _cmd_tune_constant(args, set_scenarios(args.set))
    out = Path(args.out)
    bar = tqdm(unit="run", disable=not sys.stderr.isatty())

    def progress(n: int, total: int) -> None:
        bar.total = total
        bar.update(1)

    try:
        rows = tune(settings, out, roads, speeds, scheduler=args.scheduler, workers=args.workers, progress=progress,
                    pairs=pairs)
    finally:
        bar.close()
    per, glob = summarize(rows)
    lines = ["### Linear skyhook tuned per scenario (an upper bound)", "",
             "| road | speed [km/h] | alpha | d_min | d_max | % change RMS az |", "|---|---|---|---|---|---|"]
    lines += [f"| {r['road']} | {r['speed_kmh']:g} | {r['alpha']:g} | {r['d_min']:g} | {r['d_max']:g} | "
              f"{r['rms_change_pct']:+.1f} |" for r in per]
    lines += ["", f"Mean over scenarios, tuned per scenario: {sum(r['rms_change_pct'] for r in per) / len(per):+.1f} %",
              "", "### One setting for all scenarios (the product)", "",
              f"alpha {glob['alpha']:g}, d_min {glob['d_min']:g} N s/m, d_max {glob['d_max']:g} N s/m: mean "
              f"{glob['mean_change_pct']:+.1f} %, worst scenario {glob['worst_change_pct']:+.1f} %", ""]
    text = "\n".join(lines)
    with atomic_path(out / "tune_summary.md") as tmp:
        tmp.write_text(text)
    with atomic_path(out / "tuned_global.toml") as tmp:
        tmp.write_text("[controller]\n" + "".join(f"{k} = {glob[k]!r}\n" for k in ("alpha", "d_min", "d_max")))
    print(text)
    print(f"wrote {out / 'tune_runs.csv'}, {out / 'tune_summary.md'}, {out / 'tuned_global.toml'} "
          "(use it with: rig evaluate-comfort --params)")
    return 0


def add_comfort_commands(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser("evaluate-comfort", help="passive vs proposed vs oracle vs the other laws: Tables 4.2-4.5",
                        description="Straight line, constant speed, a 20 s window after a 10 s lead; passive (Table "
                        "2.1) against the proposed system (shipped virtual sensor + linear skyhook), the oracle "
                        "skyhook (bench truth) and the other control laws. Writes comfort.csv, comfort.md and the "
                        "time and PSD figures per road.")
    ev.add_argument("--out", required=True, help="output folder")
    ev.add_argument("--road", help="only this road (name or .crg); default the four thesis roads")
    ev.add_argument("--speed", type=positive_float, default=None,
                    help="only this speed [km/h]; default 10, 20, 25")
    ev.add_argument("--set", choices=SET_NAMES, default="thesis",
                    help="road set: thesis (the 12 thesis scenarios, Tables 4.2-4.5; default), tuning or held-out "
                    "(disjoint fresh roads at 10-80 km/h; see rig/comfort/sets.py)")
    ev.add_argument("--systems", nargs="+", help="only these systems (passive and passive-equivalent are always "
                    "included)")
    ev.add_argument("--params", help="TOML with the linear skyhook's alpha, d_min, d_max ([controller] table)")
    ev.add_argument("--over-bus", action="store_true",
                    help="run each closed loop through the plant and ECU processes in lock-step over the hub")
    ev.set_defaults(func=_cmd_evaluate, parser=ev)
    tu = sub.add_parser("tune", help="search the linear skyhook's alpha, d_min, d_max on dask.distributed",
                        description="Grid search per scenario (an upper bound) and for one setting over all "
                        "scenarios (the product). Runs on a LocalCluster bound to 127.0.0.1, or on --scheduler. "
                        "Every finished run is appended to DIR/tune_runs.csv: rerun the same command to resume.")
    tu.add_argument("--out", required=True, help="output folder (resumes if it holds tune_runs.csv)")
    tu.add_argument("--scheduler", help="dask scheduler address, e.g. tcp://HOST:8786 (default: a local cluster)")
    tu.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    tu.add_argument("--alpha", type=_floats, help="alpha values (default 0.2,0.4,0.6,0.8,1.0)")
    tu.add_argument("--d-min", type=_floats, help="d_min values [N s/m] (default 1000,1500,2000)")
    tu.add_argument("--d-max", type=_floats, help="d_max values [N s/m] (default 3000,4500,6000)")
    tu.add_argument("--road", help="only this road")
    tu.add_argument("--speed", type=positive_float, default=None, help="only this speed [km/h]")
    tu.add_argument("--set", choices=SET_NAMES, default="thesis",
                    help="road set to tune on: thesis (default, the 12 thesis scenarios) or tuning (the set meant "
                    "for it); held-out is refused: tuning on it would make the headline in-sample")
    tu.add_argument("--law", choices=("skyhook-linear", "constant"), default="skyhook-linear",
                    help="what to tune: skyhook-linear (the alpha, d_min, d_max grid; default) or constant (the best "
                    "constant current per mode under its limits, the best-constant reference: constant_sweep.csv, "
                    "best_constant.json)")
    tu.add_argument("--mode", nargs="+", choices=MODES, default=list(MODES),
                    help="operating modes whose limits the choice respects (with --law constant; default both): "
                    "comfort (tyre-load variation +25 %%, lift-offs +50 %%, compression within 80 mm of bump "
                    "clearance, against passive-equivalent) and balanced (no worse than passive-equivalent)")
    tu.set_defaults(func=_cmd_tune, parser=tu)
