"""The comfort commands of ``rig``: evaluate-comfort (thesis ch. 4 and more)."""

from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path

from common.atomic_io import atomic_path
from common.cli import positive_float, whole_number
from ecu.calibration import law_bias_time_arg
from plant.sensor_profiles import EXACT, PROFILES
from rig.comfort.sets import SET_NAMES


def _progress_bar(total: int, what: str):
    """A tqdm bar on a terminal; on a pipe one line per step instead (a log keeps the progress too)."""
    from tqdm import tqdm

    tty = sys.stderr.isatty()
    bar = tqdm(total=total, unit=what, disable=not tty)
    count = [0]

    def step(label: str) -> None:
        count[0] += 1
        bar.update(1)
        if not tty:
            print(f"rig evaluate-comfort: {count[0]}/{total} {what}s ({label})", file=sys.stderr, flush=True)

    return bar, step


def _model_for(args: argparse.Namespace):
    """The sensor each road is driven with, and whether it was trained on that road."""
    from ecu.virtual_sensor import SHIPPED_MODEL, THESIS_MODEL, VirtualSensor
    from rig.sensor.provenance import training_set

    if args.leave_one_road_out:
        from rig.sensor.leave_road_out import model_without

        def model_for(road: str) -> Path:
            return model_without(args.leave_one_road_out, road)
    else:
        model = Path(args.model) if args.model else (THESIS_MODEL if args.set == "thesis" else SHIPPED_MODEL)
        VirtualSensor.load(model)  # a bad model fails before any run

        def model_for(road: str) -> Path:
            return model
    seen = functools.lru_cache(maxsize=None)(training_set)  # one read of a model's metadata, not one per row
    return model_for, (lambda road: seen(model_for(road)).covers(road))


def _calibration(args: argparse.Namespace):
    """The ECU calibration of the runs: the default one, with --law-bias-time if given (None: the default)."""
    if not args.law_bias_time:
        return None
    from dataclasses import replace

    from ecu.calibration import EcuCalibration

    return replace(EcuCalibration(), law_bias_time_s=args.law_bias_time)


def _cmd_evaluate_set(args: argparse.Namespace, out: Path) -> int:
    """--set tuning|held-out: the protocol of rig/comfort/protocol.py, headline.json and the Pareto figure."""
    from rig.comfort.evaluate import write_csv
    from rig.comfort.headline import headline, headline_text, write_headline
    from rig.comfort.limits import MODES
    from rig.comfort.plots import plot_road
    from rig.comfort.protocol import evaluate_set
    from rig.comfort.set_tables import plot_pareto, set_markdown
    from rig.comfort.sets import scenarios
    from rig.comfort.tuned import SHIPPED_TUNED, load_tuned

    for flag in ("systems", "params", "over_bus", "road", "leave_one_road_out"):
        if getattr(args, flag):
            args.parser.error(f"--{flag.replace('_', '-')} applies to --set thesis only; --set {args.set} runs the "
                              "whole protocol with the tuned settings (--tuned)")
    tuned = load_tuned(args.tuned or SHIPPED_TUNED)
    model_for, in_sample_for = _model_for(args)
    chosen = list(scenarios(args.set))
    bar, step = _progress_bar(len(chosen), "scenario")
    try:
        results = evaluate_set(chosen, tuned, model_for, in_sample_for, scheduler=args.scheduler,
                               workers=args.workers, progress=step, sensor_errors=args.sensor_errors,
                               cal=_calibration(args))
    finally:
        bar.close()
    rows = [r for res in results for r in res.rows]
    proposed = {mode: tuned.proposed_law(mode) for mode in MODES}
    doc = headline(rows, args.set, proposed, args.law_bias_time)
    write_csv(rows, out / "comfort.csv")
    write_headline(doc, out / "headline.json")
    md = (f"## Comfort on the {args.set} set\n\n" + headline_text(doc) + "\n" + set_markdown(rows, proposed))
    with atomic_path(out / "comfort.md") as tmp:
        tmp.write_text(md)
    plot_pareto(rows, proposed, out / f"pareto_{args.set}.png", f"{args.set} set")
    for sc, res in zip(chosen, results, strict=True):
        plot_road(sc.road, {(sc.speed_kmh, "passive-equivalent"): res.kept["passive-equivalent"],
                            (sc.speed_kmh, "proposed"): res.kept["proposed"]}, out)
    if not getattr(args, "quiet", False):  # rig report gathers the tables itself
        print(md)
        print(f"wrote {out / 'comfort.csv'}, {out / 'comfort.md'}, {out / 'headline.json'}, "
              f"{out / f'pareto_{args.set}.png'} and {2 * len(chosen)} figures")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ecu.controllers import load_controller_params
    from rig.comfort.evaluate import evaluate_matrix, goals, systems_table, thesis_tables, write_csv
    from rig.comfort.plots import plot_road
    from rig.comfort.runs import default_systems, passive_equivalent, simulate

    out = Path(args.out)
    if args.set != "thesis" and (args.road or args.speed is not None):
        args.parser.error("--set names its own roads and speeds: give --set or --road/--speed, not both")
    if args.set != "thesis":
        out.mkdir(parents=True, exist_ok=True)
        return _cmd_evaluate_set(args, out)
    if args.tuned:
        args.parser.error("--tuned applies to --set tuning|held-out; "
                          "--set thesis reproduces chapter 4 with --controller-params")
    if args.over_bus and args.sensor_errors != EXACT:
        args.parser.error("--sensor-errors runs in-process only: the plant process has no sensor-error option")
    if args.over_bus and args.law_bias_time:
        args.parser.error("--law-bias-time runs in-process only (over the bus: ecu run --law-bias-time)")
    if args.leave_one_road_out and (args.over_bus or args.model):
        args.parser.error("--leave-one-road-out picks the sensor per road: not with --over-bus or --model")
    systems = default_systems(load_controller_params(args.params, "skyhook-linear"))  # a bad file fails first
    systems = [systems[0], passive_equivalent(), *systems[1:]]  # both references first
    model_for, in_sample_for = _model_for(args)
    out.mkdir(parents=True, exist_ok=True)
    from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH

    roads = [args.road] if args.road else list(THESIS_ROADS)
    speeds = [args.speed] if args.speed is not None else list(THESIS_SPEEDS_KMH)
    if args.systems:
        wanted = set(args.systems) | {"passive", "passive-equivalent"}
        systems = [s for s in systems if s.name in wanted]
    sensor_systems = {s.name for s in systems if s.controller != "passive" and not s.oracle}

    from rig.comfort.protocol import thesis_errors

    errors = thesis_errors([(r, v) for r in roads for v in speeds], args.sensor_errors)
    cal = _calibration(args)

    def runner(system, road: str, speed: float):
        if args.over_bus:
            from rig.comfort.over_bus import simulate_over_bus
            return simulate_over_bus(system, road, speed, model_for(road))
        return simulate(system, road, speed, model_for(road), sensor_errors=errors[(road, speed)], cal=cal)

    kept: dict[str, dict] = {}

    pe_runs: dict[tuple[str, float], object] = {}

    def keep(road, speed, system, res) -> None:
        if system in ("passive", "proposed"):
            kept.setdefault(road, {})[(speed, system)] = res
        if system == "passive-equivalent":
            pe_runs[(road, speed)] = res

    references = not args.systems  # a full table gets best-constant and the bound too
    n_scen = len(roads) * len(speeds)
    bar, step = _progress_bar(n_scen * len(systems) + (n_scen if references else 0), "run")
    try:
        rows = evaluate_matrix(systems, runner, roads, speeds, progress=step, keep=keep)
        if references:
            from rig.comfort.thesis_refs import add_references
            from rig.comfort.tuned import SHIPPED_TUNED, load_tuned

            rows = add_references(rows, pe_runs, load_tuned(SHIPPED_TUNED), progress=step)
    finally:
        bar.close()
    def uses_sensor(r) -> bool:  # a bound row is the run it came from
        return (r.source.split(" (")[0] if r.system == "bound" else r.system) in sensor_systems

    rows = [replace(r, in_sample=uses_sensor(r) and in_sample_for(r.road), sensor_errors=args.sensor_errors)
            for r in rows]
    write_csv(rows, out / "comfort.csv")
    n_in = sum(r.in_sample for r in rows)
    loro = ("The sensor on each road was trained without that road (--leave-one-road-out): in-sample runs "
            f"{n_in}.\n\n" if args.leave_one_road_out else
            f"In-sample runs (the sensor was trained on the road): {n_in} of {len(rows)}.\n\n")
    if args.sensor_errors != EXACT:
        loro += (f"The ECU read its sensors with the {args.sensor_errors} sensor errors (plant/sensor_profiles.py), "
                 "each scenario its own biases and noise.\n\n")
    if args.law_bias_time:
        loro += f"The law's body velocity had the DC blocker at {args.law_bias_time:g} s (--law-bias-time).\n\n"
    md = loro + thesis_tables(rows) + "\n" + systems_table(rows) + "\n" + goals(rows)
    with atomic_path(out / "comfort.md") as tmp:
        tmp.write_text(md)
    for road, runs in kept.items():
        plot_road(road, runs, out)
    if not getattr(args, "quiet", False):
        print(md)
        print(f"wrote {out / 'comfort.csv'}, {out / 'comfort.md'} and {2 * len(kept)} figures")
    return 0


def evaluate_arguments(**given) -> argparse.Namespace:
    """What ``rig evaluate-comfort --out OUT`` parses, every option at its default, ``given`` on top.

    Why: a caller that runs the evaluation itself (``rig report``) then gets every option the command has,
    also those added after it was written."""
    parser = argparse.ArgumentParser(prog="rig")
    add_comfort_commands(parser.add_subparsers())
    args = parser.parse_args(["evaluate-comfort", "--out", str(given["out"])])
    for name, value in given.items():
        setattr(args, name, value)
    return args


def add_comfort_commands(sub: argparse._SubParsersAction) -> None:
    ev = sub.add_parser("evaluate-comfort", help="passive vs proposed vs oracle vs the other laws: Tables 4.2-4.5",
                        description="Straight line, constant speed, a 20 s window after a 10 s lead; passive (Table "
                        "2.1) against the proposed system (shipped virtual sensor + linear skyhook), the oracle "
                        "skyhook (bench truth) and the other control laws. Writes comfort.csv, comfort.md and the "
                        "time and PSD figures per road. With --set tuning or held-out: the whole protocol against "
                        "passive-equivalent (references passive, passive-equivalent, best-constant and the bound; "
                        "every law with its tuned setting per mode; the mode's road-holding and travel limits), "
                        "plus headline.json and the Pareto figure pareto_SET.png. Every row of comfort.csv has its "
                        "set, mode, reference and in_sample flag.")
    ev.add_argument("--out", required=True, help="output folder")
    ev.add_argument("--road", help="only this road (name or .crg); default the four thesis roads")
    ev.add_argument("--speed", type=positive_float, default=None,
                    help="only this speed [km/h]; default 10, 20, 25")
    ev.add_argument("--set", choices=SET_NAMES, default="thesis",
                    help="road set: thesis (the 12 thesis scenarios, Tables 4.2-4.5; default), tuning or held-out "
                    "(disjoint fresh roads at 10-80 km/h; see rig/comfort/sets.py)")
    ev.add_argument("--systems", nargs="+", help="only these systems (passive and passive-equivalent are always "
                    "included)")
    ev.add_argument("--controller-params", "--params", dest="params", metavar="FILE",
                    help="TOML with the linear skyhook's alpha, d_min, d_max ([controller] table; --params is the "
                         "old name)")
    ev.add_argument("--over-bus", action="store_true",
                    help="run each closed loop through the plant and ECU processes in lock-step over the hub")
    ev.add_argument("--model", help="virtual sensor model file or folder (default: the ECU's shipped model; for "
                    "--set thesis, chapter 4's reproduction, the thesis network ecu/models/thesis-mlp)")
    ev.add_argument("--leave-one-road-out", metavar="DIR",
                    help="--set thesis: drive each road with the sensor trained without it (DIR from 'rig train "
                    "--leave-one-road-out --out DIR'); no run is then in-sample")
    ev.add_argument("--tuned", metavar="DIR", help="--set tuning|held-out: folder with tuned_laws.json and "
                    "best_constant.json from rig tune (default: the shipped rig/comfort/tuned/)")
    ev.add_argument("--scheduler", help="--set tuning|held-out: dask scheduler address (default: a local cluster "
                    "on 127.0.0.1)")
    ev.add_argument("--workers", type=whole_number(1), default=2, help="local cluster workers (default 2)")
    ev.add_argument("--sensor-errors", choices=(EXACT, *PROFILES), default=EXACT, metavar="PROFILE",
                    help="the errors the ECU's sensors carry: exact (default) or production (the MEMS IMU, "
                    "steering and wheel-speed levels of plant/sensor_profiles.py; each scenario its own biases "
                    "and noise, the same as rig evaluate-sensor's noise variant; every system of a scenario the "
                    "same); the truth the runs are scored on stays exact; in-process only (not --over-bus)")
    ev.add_argument("--law-bias-time", type=law_bias_time_arg, default=0.0, metavar="S",
                    help="the ECU's DC blocker on the vertical acceleration before the law's heave integrator, time "
                    "constant S seconds (ecu/calibration.py law_bias_time_s; default 0: none, as the settings were "
                    "tuned); it takes an accelerometer bias out of the body velocity the law acts on")
    ev.set_defaults(func=_cmd_evaluate, parser=ev)
