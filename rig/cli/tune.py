"""``rig tune``: every control law tuned the same way under a mode's limits, or the best constant current."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.atomic_io import atomic_path
from common.cli import positive_float, whole_number
from ecu.calibration import law_bias_time_arg
from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH
from plant.sensor_profiles import EXACT, PROFILES
from rig.comfort.law_search import MAX_ITERATIONS, MIN_STEP, TUNABLE_LAWS
from rig.comfort.limits import MODES
from rig.comfort.sets import SET_NAMES


def _fraction(text: str) -> float:
    """A step as a fraction of a range: 0 < F <= 0.25 (the search starts at a quarter)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= 0.25:
        raise argparse.ArgumentTypeError(f"'{text}' is not a fraction of the range in (0, 0.25], e.g. 0.03125")
    return value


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
    choices = {mode: {k: (None if isinstance(v, float) and v != v else v)  # JSON has no NaN: null
                      for k, v in dataclasses.asdict(choose(rows, mode)).items()} for mode in args.mode}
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


def _cmd_tune_laws(args: argparse.Namespace, scenarios) -> int:
    """The compass search of every named law, per mode, under the mode's limits (rig/comfort/law_search.py)."""
    from tqdm import tqdm

    from rig.comfort.law_search import TUNABLE_LAWS, tune_laws
    from rig.comfort.tune_conditions import RunConditions

    if scenarios is None:
        args.parser.error("the law search runs on a road set: give --set tuning (or --alpha/--d-min/--d-max for "
                          "the linear skyhook's grid on --road/--speed)")
    laws = list(TUNABLE_LAWS) if "all" in args.law else args.law
    out = Path(args.out)
    tty = sys.stderr.isatty()
    bar = tqdm(unit="run", disable=not tty)

    def progress(n: int, total: int) -> None:
        if tty:
            bar.total = total
            bar.n = n
            bar.refresh()
        elif n == total or n % 25 == 0:
            print(f"rig tune: {n}/{total} runs of this batch", file=sys.stderr, flush=True)

    conditions = RunConditions(args.sensor_errors, args.law_bias_time)
    try:
        doc = tune_laws(laws, args.mode, scenarios, args.set, out, args.scheduler, args.workers, progress,
                        args.min_step, args.max_iterations, args.max_oracle_gap, conditions)
    finally:
        bar.close()
    under = f", the ECU reading its sensors with {conditions.describe()}" if conditions.describe() else ""
    print(f"tuned on the {args.set} set ({len(scenarios)} scenarios{under}), a_w change against "
          "passive-equivalent:")
    for law in laws:
        for mode in args.mode:
            r = doc["laws"][law][mode]
            setting = ", ".join(f"{k} {v:g}" for k, v in r["params"].items())
            n = r["scenarios_breaking"]
            limits = "limits met" if r["meets_limits"] else f"limits broken on {n} scenario{'s' * (n != 1)}"
            edge = f"; at an end of its range: {', '.join(r['at_box_edge'])}" if r["at_box_edge"] else ""
            if "oracle_gap_pct_max" in r:
                edge += f"; gap to its oracle twin at most {r['oracle_gap_pct_max']:+.1f} %"
            print(f"  {law:15s} {mode:9s} {setting}: mean {r['aw_change_pct_mean']:+.1f} %, worst "
                  f"{r['aw_change_pct_worst']:+.1f} %, {limits} ({r['points_evaluated']} settings{edge})")
    print(f"wrote {out / 'tune_runs.csv'} and {out / 'tuned_laws.json'} "
          "(use it with: rig evaluate-comfort --tuned)")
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
    from rig.comfort.sets import scenarios as set_scenarios

    if args.max_oracle_gap is not None and ("constant" in args.law or args.alpha or args.d_min or args.d_max):
        args.parser.error("--max-oracle-gap is a constraint of the law search: not with --law constant or the "
                          "--alpha/--d-min/--d-max grid")
    if (args.sensor_errors != EXACT or args.law_bias_time) and ("constant" in args.law or args.alpha or args.d_min
                                                                or args.d_max):
        args.parser.error("--sensor-errors and --law-bias-time apply to the law search: a constant current reads "
                          "no sensor, and the --alpha/--d-min/--d-max grid runs with exact sensors")
    if "constant" in args.law:
        if len(args.law) > 1:
            args.parser.error("--law constant is its own sweep: tune it alone")
        return _cmd_tune_constant(args, set_scenarios(args.set))
    if not (args.alpha or args.d_min or args.d_max):
        return _cmd_tune_laws(args, None if args.road or args.speed is not None else set_scenarios(args.set))
    if args.law != ["skyhook-linear"]:
        args.parser.error("--alpha, --d-min and --d-max are the linear skyhook's grid: use them with "
                          "--law skyhook-linear only")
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
          "(use it with: rig evaluate-comfort --controller-params)")
    return 0


def add_tune_command(sub: argparse._SubParsersAction) -> None:
    tu = sub.add_parser("tune", help="tune each control law (or the constant current) under a mode's limits, on "
                        "dask.distributed",
                        description="Every law the same way: a compass search over the damper's range from the "
                        "corners and centre of its parameter box, scored by the mean ISO 2631 a_w change against "
                        "passive-equivalent on the set, with the mode's road-holding and travel limits as "
                        "constraints (rig/comfort/law_search.py). With --alpha/--d-min/--d-max: the thesis-era grid "
                        "of the linear skyhook (RMS az against passive, per scenario and for all). Runs on a "
                        "LocalCluster bound to 127.0.0.1, or on --scheduler. Every finished run is appended to "
                        "DIR/tune_runs.csv: rerun the same command to resume.")
    tu.add_argument("--out", required=True, help="output folder (resumes if it holds tune_runs.csv)")
    tu.add_argument("--scheduler", help="dask scheduler address, e.g. tcp://HOST:8786 (default: a local cluster)")
    tu.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    tu.add_argument("--alpha", type=_floats, help="the thesis-era grid instead of the search: alpha values "
                    "(default 0.2,0.4,0.6,0.8,1.0)")
    tu.add_argument("--d-min", type=_floats, help="the thesis-era grid: d_min values [N s/m] (default 1000,1500,2000)")
    tu.add_argument("--d-max", type=_floats, help="the thesis-era grid: d_max values [N s/m] (default 3000,4500,6000)")
    tu.add_argument("--road", help="the thesis-era grid only: this road (with --set thesis)")
    tu.add_argument("--speed", type=positive_float, default=None,
                    help="the thesis-era grid only: this speed [km/h] (with --set thesis)")
    tu.add_argument("--set", choices=SET_NAMES, default="tuning",
                    help="road set to tune on: tuning (default, the set meant for it) or thesis (the 12 thesis "
                    "scenarios); held-out is refused: tuning on it would make the headline in-sample")
    tu.add_argument("--law", nargs="+", choices=(*TUNABLE_LAWS, "all", "constant"), default=["skyhook-linear"],
                    metavar="LAW", help="what to tune (default skyhook-linear): one or more of "
                    f"{', '.join(TUNABLE_LAWS)}, or all, each by the same compass search over the damper's range "
                    "under the mode's limits (tune_runs.csv, tuned_laws.json); or constant (the best constant "
                    "current per mode, the best-constant reference: constant_sweep.csv, best_constant.json)")
    tu.add_argument("--min-step", type=_fraction, default=MIN_STEP, metavar="F",
                    help="the law search's smallest step, as a fraction of each parameter's range (default "
                    f"{MIN_STEP:g}: an eighth); every law searched in one command gets the same")
    tu.add_argument("--max-iterations", type=whole_number(1), default=MAX_ITERATIONS, metavar="N",
                    help=f"the law search's compass steps after its start grid, moves and halvings (default "
                    f"{MAX_ITERATIONS}); a smaller --min-step needs more")
    tu.add_argument("--max-oracle-gap", type=positive_float, default=None, metavar="PCT",
                    help="the law search only: a setting whose a_w with the virtual sensor is more than PCT %% above "
                    "its oracle twin's (the same law and setting fed the true wheel velocities) on a scenario "
                    "breaks there, as a limit would (each setting then runs twice; default: no such constraint)")
    tu.add_argument("--mode", nargs="+", choices=MODES, default=list(MODES),
                    help="operating modes whose limits the tuning respects (default both): "
                    "comfort (tyre-load variation +25 %%, lift-offs +50 %%, compression within 80 mm of bump "
                    "clearance, against passive-equivalent) and balanced (no worse than passive-equivalent)")
    tu.add_argument("--sensor-errors", choices=(EXACT, *PROFILES), default=EXACT, metavar="PROFILE",
                    help="the law search only: the errors the ECU's sensors carry in every run, exact (default) or "
                    "production (plant/sensor_profiles.py; scenario k of the set draws its own, the same for every "
                    "setting and as rig evaluate-comfort --sensor-errors draws them); recorded in tuned_laws.json, "
                    "and a folder holds runs of one kind only")
    tu.add_argument("--law-bias-time", type=law_bias_time_arg, default=0.0, metavar="S",
                    help="the law search only: the ECU's DC blocker before the law's heave integrator, time constant "
                    "S seconds, in every run (as rig evaluate-comfort --law-bias-time; default 0: none)")
    tu.set_defaults(func=_cmd_tune, parser=tu)
