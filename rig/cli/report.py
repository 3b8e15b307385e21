"""``rig report`` and ``rig demo``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ecu.virtual_sensor import SHIPPED_MODEL, THESIS_MODEL

ROOT = Path(__file__).resolve().parents[2]


def _note(text: str) -> None:
    """Progress goes to stderr, one line per step, so stdout holds only the page's path."""
    print(f"rig report: {text}", file=sys.stderr, flush=True)


def _cmd_report(args: argparse.Namespace) -> int:
    from plant.scenario import THESIS_ROADS
    from rig.errors import RigError
    from rig.report.page import build_report, figure_key, markdown_to_html
    from rig.report.provenance import provenance, provenance_html

    out = Path(args.out)
    if args.readme:  # checked before minutes of evaluation, not after
        from rig.report.readme_headline import current_block

        current_block(Path(args.readme))
    if args.held_out and not (Path(args.held_out) / "headline.json").is_file():
        raise RigError(f"{args.held_out}: no headline.json; make it with 'rig evaluate-comfort --set held-out "
                       f"--out {args.held_out}'")
    out.mkdir(parents=True, exist_ok=True)
    sensor, comfort = args.sensor, args.comfort
    if sensor is None:
        from ecu.virtual_sensor import VirtualSensor
        from rig.sensor.dataset import DatasetSpec, build_dataset
        from rig.sensor.evaluate import evaluate_on_dataset, write_report

        sensor = out / "sensor"
        _note("Table 2.4: the thesis network on the thesis dataset (random split)")
        write_report(evaluate_on_dataset(VirtualSensor.load(THESIS_MODEL), build_dataset(DatasetSpec())),
                     Path(sensor), "Table 2.4: the thesis network, random split", str(THESIS_MODEL))
    from rig.cli.comfort import _cmd_evaluate, evaluate_arguments

    def evaluate(folder: Path, set_name: str, params) -> None:
        model = str(THESIS_MODEL) if set_name == "thesis" else None  # chapter 4's reproduction: the thesis network
        _cmd_evaluate(evaluate_arguments(out=str(folder), params=params, set=set_name, model=model,
                                         tuned=args.tuned if set_name != "thesis" else None, workers=2,
                                         parser=args.parser, quiet=True))

    held_out = args.held_out
    if held_out is None:
        held_out = out / "held-out"
        _note("evaluating the held-out set (the headline)")
        evaluate(held_out, "held-out", None)
    tuning_set = args.tuning_set
    if tuning_set is None:
        tuning_set = out / "tuning"
        _note("evaluating the tuning set (in-sample for the tuned settings, by design)")
        evaluate(tuning_set, "tuning", None)
    if comfort is None:
        comfort = out / "comfort"
        _note("evaluating the thesis set (chapter 4's reproduction)")
        evaluate(comfort, "thesis", args.params)
    study = Path(args.study) if args.study else None
    sections = [("Headline: the held-out set, against passive-equivalent", Path(held_out), "pareto_*.png"),
                ("The tuning set (the tuned settings are in-sample here, and marked so)", Path(tuning_set),
                 "pareto_*.png"),
                ("Virtual sensor: model card of the ECU's default sensor", SHIPPED_MODEL),
                ("Virtual sensor: Table 2.4, the thesis network on the random split (computed now; "
                 f"its model card is {THESIS_MODEL.relative_to(ROOT)}/MODEL_CARD.md)", Path(sensor)),
                ("Virtual sensor: ablations, split by scenario, other models", study),
                ("Ride comfort: the thesis set (chapter 4's reproduction; the sensor was trained on these roads)",
                 Path(comfort)),
                ("Controller tuning", Path(args.tune) if args.tune else None)]
    _note("writing the page")
    config = {"held-out set": _given(args.held_out), "tuning set": _given(args.tuning_set),
              "thesis set": _given(args.comfort), "sensor metrics": _given(args.sensor),
              "tuned settings": args.tuned or "the shipped rig/comfort/tuned/",
              "controller parameters (thesis set)": args.params or "the thesis's",
              "studies": args.study or "not given", "tuning runs": args.tune or "not given"}
    summary_md = _summary_markdown(Path(held_out))
    preface = ("<div class='summary'><h2>Summary</h2>" + markdown_to_html(summary_md) + "</div>" if summary_md
               else "") + "<h2>Provenance</h2>" + provenance_html(
        provenance(["rig", *sys.argv[1:]], [SHIPPED_MODEL, THESIS_MODEL], config))
    page = build_report(sections, out / "report.html", "Ride comfort by virtual sensing of unsprung velocity",
                        preface=preface, key=figure_key(THESIS_ROADS), drop_text=summary_md)
    if args.readme:
        from rig.report.readme_headline import update_readme

        update_readme(Path(args.readme), Path(held_out) / "headline.json")
        _note(f"updated the headline of {args.readme} from {Path(held_out) / 'headline.json'}")
    _note(f"{page.stat().st_size // 1024} kB, self-contained")
    print(page)
    return 0


def _given(folder: str | None) -> str:
    return folder if folder else "computed now"


def _summary_markdown(held_out: Path) -> str:
    """The held-out set's headline (the README's, from the same file), shown once, on top of the page."""
    from rig.comfort.headline import headline_text, read_headline

    path = held_out / "headline.json"
    return headline_text(read_headline(path)) if path.is_file() else ""


def _cmd_demo(args: argparse.Namespace) -> int:
    from plant.sim_result import read_parquet
    from rig.bench.launcher import LaunchError
    from rig.bench.run import BenchOptions, run_bench
    from rig.comfort.evaluate import score, thesis_tables
    from rig.comfort.plots import plot_road
    from rig.comfort.runs import LEAD_S, WINDOW_S, System, simulate

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    road, speed, duration = "cleats", 20.0, LEAD_S + WINDOW_S
    print(f"reference: passive car (Table 2.1 dampers) on {road} at {speed:g} km/h, {duration:g} s")
    passive = simulate(System("passive", plant_passive=True), road, speed)
    print("proposed: plant and ECU as separate processes over the CAN hub, lock-step, virtual sensor + "
          "linear skyhook")
    outcome = run_bench(BenchOptions(road=road, speed_kmh=speed, duration_s=duration, mode="lockstep",
                                     controller="skyhook-linear", model=str(SHIPPED_MODEL),
                                     log=str(out / "demo.log"), record=str(out / "proposed.parquet")))
    if not outcome.ok:
        raise LaunchError(f"the bench run failed: {outcome.plant_summary}")
    proposed = read_parquet(out / "proposed.parquet")
    ref = score(passive, road, speed, "passive", None)
    rows = [ref, score(proposed, road, speed, "proposed", ref.az_rms)]
    print(thesis_tables(rows))
    print(f"ISO 2631-1 weighted RMS a_w: passive {rows[0].a_w:.3f}, proposed {rows[1].a_w:.3f} m/s^2; "
          f"tyre-load variation {rows[0].tyre_load_rms_rel:.3f} -> {rows[1].tyre_load_rms_rel:.3f}")
    figs = plot_road(road, {(speed, "passive"): passive, (speed, "proposed"): proposed}, out)
    print(f"bus: {outcome.plant_summary}")
    print(f"wrote {out / 'demo.log'} (candump), {out / 'proposed.parquet'}, {', '.join(str(f) for f in figs)}")
    return 0


def add_report_commands(sub: argparse._SubParsersAction) -> None:
    rp = sub.add_parser("report", help="one self-contained HTML report with every table and figure",
                        description="Gathers the shipped model card, the sensor metrics, the comfort tables and "
                        "figures (computed now unless given) and, if given, the studies and the tuning.")
    rp.add_argument("--out", required=True, help="output folder (report.html)")
    rp.add_argument("--sensor", help="folder from 'rig evaluate-sensor' (default: evaluate now)")
    rp.add_argument("--comfort", help="folder from 'rig evaluate-comfort' on the thesis set (default: evaluate now)")
    rp.add_argument("--held-out", help="folder from 'rig evaluate-comfort --set held-out', the headline (default: "
                    "evaluate now, about 10 minutes on 2 cores)")
    rp.add_argument("--tuning-set", help="folder from 'rig evaluate-comfort --set tuning' (default: evaluate now)")
    rp.add_argument("--tuned", help="tuned settings folder for the held-out evaluation (default: the shipped "
                    "rig/comfort/tuned/)")
    rp.add_argument("--study", help="folder from 'rig sensor-study'")
    rp.add_argument("--tune", help="folder from 'rig tune'")
    rp.add_argument("--controller-params", "--params", dest="params", metavar="FILE",
                    help="linear skyhook parameters TOML for the comfort evaluation (--params is the old name)")
    rp.add_argument("--readme", help="also rewrite this README's headline block from the held-out headline.json")
    rp.set_defaults(func=_cmd_report, parser=rp)
    dm = sub.add_parser("demo", help="the headline: cleats at 20 km/h, passive vs proposed over the bus",
                        description="Passive reference, then plant and ECU as separate processes over the hub in "
                        "lock-step with the shipped virtual sensor and the linear skyhook; prints the comfort "
                        "table, writes the plots and the candump log.")
    dm.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    dm.set_defaults(func=_cmd_demo)
