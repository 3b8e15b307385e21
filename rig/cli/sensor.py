"""The virtual-sensor commands of ``rig``: dataset, train, evaluate-sensor."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.cli import positive_float
from ecu.controllers import controller_names
from ecu.virtual_sensor import SHIPPED_MODEL, THESIS_MODEL
from plant.roads.cli_args import add_road_repeat_argument
from rig.cli.sensor_corpus import add_corpus_options


def _hidden(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--hidden takes comma-separated layer sizes, got '{text}'") from None
    if not sizes or any(s <= 0 for s in sizes):
        raise argparse.ArgumentTypeError("--hidden layer sizes must be positive")
    return sizes


def _cmd_dataset(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rig.sensor.dataset import DatasetSpec, build_dataset, write_dataset

    spec = DatasetSpec(controller=args.controller, seed=args.seed, steering=args.steering)
    bar = tqdm(total=len(spec.scenarios()), unit="scenario", disable=not sys.stderr.isatty())
    data = build_dataset(spec, progress=lambda _s: bar.update(1))
    bar.close()
    out = write_dataset(data, spec, args.out)
    n = data["time"].size
    counts = ", ".join(f"{s} {int((data['split'] == s).sum())}" for s in ("train", "val", "test"))
    print(f"wrote {out / 'dataset.parquet'}: {n} samples from {len(spec.scenarios())} scenarios ({counts})")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rig.cli.sensor_corpus import cmd_train_corpus, refuse_corpus_options
    from rig.sensor.dataset import load_dataset

    if args.corpus:
        return cmd_train_corpus(args)
    if refuse_corpus_options(args):
        return 2
    if args.epochs is None:
        args.epochs = 100
    from rig.sensor.pipeline import train_corner_models
    from rig.sensor.train import TrainConfig

    data, manifest = load_dataset(args.data)
    cfg = TrainConfig(hidden=args.hidden or TrainConfig().hidden, epochs=args.epochs, seed=args.seed)
    if args.leave_one_road_out:
        from rig.sensor.leave_road_out import train_leave_one_road_out

        folders = train_leave_one_road_out(data, manifest, args.out, cfg, on_road=lambda road: print(
            f"rig train: the four corners without {road}", file=sys.stderr, flush=True))
        print(f"wrote {', '.join(str(f) for f in folders)} (use with: rig evaluate-comfort --set thesis "
              f"--leave-one-road-out {args.out})")
        return 0
    bar = tqdm(total=4 * cfg.epochs, unit="epoch", disable=not sys.stderr.isatty())

    def on_epoch(corner: str, epoch: int, train_loss: float, val_loss: float) -> None:
        bar.set_description(f"{corner.upper()} val {val_loss ** 0.5:.4f} m/s")
        bar.update(1)

    try:
        rows = train_corner_models(data, manifest, args.out, cfg, on_epoch=on_epoch)
    finally:
        bar.close()
    for m in rows:
        print(f"{m.corner.upper()}  val RMSE {m.val_rmse:.4f}  test RMSE {m.test_rmse:.4f}  R^2 {m.r2:.4f}  "
              f"MAE {m.mae:.4f} m/s")
    print(f"wrote {args.out}/{{fl,fr,rl,rr}}.onnx, MODEL_CARD.md, sensor_metrics.csv")
    return 0


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor.evaluate import evaluate_on_dataset, write_report

    wrong = ("--road and --speed go together" if bool(args.road) != (args.speed is not None)
             else "--in-loop drives a road set: give --set too" if args.in_loop and not args.set
             else "--tuned names the laws of --in-loop: give --in-loop MODE too" if args.tuned and not args.in_loop
             else None)
    if wrong:
        print(f"rig evaluate-sensor: error: {wrong} (see 'rig evaluate-sensor --help')", file=sys.stderr)
        return 2
    out = Path(args.out)
    if args.models is None:
        args.models = str(SHIPPED_MODEL if (args.set or args.road) else THESIS_MODEL)
    if args.set:
        from rig.cli.sensor_set import evaluate_set

        return evaluate_set(args, out)
    if args.models == "kalman" or (args.variants and not args.road):
        print("rig evaluate-sensor: error: " + ("'kalman' is scored with --set, and beside the model with --road; "
              "give a model file or folder" if args.models == "kalman" else "--variants goes with --set or --road"),
              file=sys.stderr)
        return 2
    sensor = VirtualSensor.load(args.models)
    out.mkdir(parents=True, exist_ok=True)
    if args.road:
        from rig.cli.sensor_road import evaluate_road

        return evaluate_road(sensor, args, out)
    from rig.sensor.dataset import DatasetSpec, build_dataset, load_dataset
    data = load_dataset(args.data)[0] if args.data else build_dataset(DatasetSpec())
    rows = evaluate_on_dataset(sensor, data)
    md = write_report(rows, out, "Table 2.4: virtual sensor, random split", model=str(args.models))
    print(md.read_text())
    print(f"wrote {out / 'sensor_metrics.csv'} and {md}")
    return 0


def _write_study(out: Path, parts: list[str], rows: list) -> None:
    """Rewrite both outputs with everything so far: an interrupted study keeps what it finished."""
    import csv
    import dataclasses

    from common.atomic_io import atomic_path
    from rig.sensor.studies import StudyRow

    with atomic_path(out / "sensor_studies.md") as tmp:
        tmp.write_text("\n".join(parts))
    with atomic_path(out / "sensor_studies.csv") as tmp, tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=[f.name for f in dataclasses.fields(StudyRow)])
        w.writeheader()
        for r in rows:
            w.writerow(dataclasses.asdict(r))


def _cmd_study(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ecu.virtual_sensor import VirtualSensor
    from rig.sensor import studies as S
    from rig.sensor.compare import compare, summary
    from rig.sensor.dataset import DatasetSpec, build_dataset, load_dataset
    from rig.sensor.evaluate import evaluate_on_dataset
    from rig.sensor.train import TrainConfig

    cfg = TrainConfig(epochs=args.epochs)
    data, manifest = load_dataset(args.data) if args.data else (build_dataset(DatasetSpec()), {})
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    parts: list[str] = []
    rows: list = []
    jobs = []
    if "ablations" in args.only:
        jobs += [("Table 2.5: steering inputs (FL)", "table_2_5", data, S.table_2_5(), S.THESIS_2_5),
                 ("Table 2.6: pitch, roll and yaw (FL)", "table_2_6", data, S.table_2_6(), S.THESIS_2_6),
                 ("Thesis inconsistencies: network size and input count (FL)", "extra", data, S.extra_variants(),
                  None)]
        sine = build_dataset(DatasetSpec(roads=("parallel",), steering="sine"))
        jobs.append(("Table 2.7: sine steering on parallel corrugations (FL)", "table_2_7", sine, S.table_2_7(),
                     S.THESIS_2_7))
    total = sum(len(j[3]) for j in jobs) + (48 if "scenario" in args.only else 0) + (26 if "models" in args.only else 0)
    if "baselines" in args.only:  # no training: the causal Kalman filter (+-10 % model error), the leak predictor
        from rig.sensor.baselines import baseline_rows
        from rig.sensor.baselines import markdown as baselines_markdown

        r = baseline_rows(data)
        rows += r
        parts.append(baselines_markdown(r))
        _write_study(out, parts, rows)
    bar = tqdm(total=total, unit="net", disable=not sys.stderr.isatty())
    try:
        for title, key, d, variants, thesis in jobs:
            r = S.run_variants(key, d, variants, cfg=cfg, progress=lambda _n: bar.update(1))
            rows += r
            parts.append(S.markdown(r, title, thesis))
            _write_study(out, parts, rows)
        thesis_loso = None
        if "scenario" in args.only:
            thesis_loso = S.leave_one_scenario_out(data, cfg=cfg, progress=lambda _n: bar.update(1))
            rows += thesis_loso
            parts.append(S.markdown(thesis_loso, "Split by scenario: thesis network, each scenario left out in turn"))
            _write_study(out, parts, rows)
        if "models" in args.only:
            r = compare(data, manifest, Path(args.export) if args.export else None, cfg, thesis_loso,
                        progress=lambda _n: bar.update(1))
            rows += r
            thesis_random = [S.StudyRow("random split", "thesis-mlp", m.corner, m.val_rmse, m.test_rmse, m.r2, m.mae)
                             for m in evaluate_on_dataset(VirtualSensor.load(THESIS_MODEL), data)]
            parts.insert(0, summary(r, thesis_random))
            parts.append(S.markdown([x for x in r if x.table == "random split"], "Random split, per corner"))
            _write_study(out, parts, rows)
    finally:
        bar.close()
    print("\n".join(parts))
    print(f"wrote {out / 'sensor_studies.md'} and {out / 'sensor_studies.csv'}")
    return 0


def add_sensor_commands(sub: argparse._SubParsersAction) -> None:
    ds = sub.add_parser("dataset", help="simulate the thesis's dataset (4 roads x 3 speeds) for the virtual sensor",
                        description="Table 2.2 scenarios at 100 Hz, first 10 s dropped, concatenated, split "
                        "0.6/0.2/0.2 at random (seeded). Writes DIR/dataset.parquet and DIR/manifest.json.")
    ds.add_argument("--out", required=True, help="output folder")
    ds.add_argument("--controller", choices=controller_names(), default=None,
                    help="collect under this semi-active law (ECU in oracle mode) instead of the passive car")
    ds.add_argument("--steering", choices=("straight", "sine"), default="straight",
                    help="steering during collection (default straight; sine: 15 deg, 0.5 Hz, as Table 2.7)")
    ds.add_argument("--seed", type=int, default=2023, help="seed of the split (default 2023)")
    ds.set_defaults(func=_cmd_dataset)
    tr = sub.add_parser("train", help="train the thesis network per corner and export ONNX",
                        description="With --data: one network per corner (Table 2.3), Adam 0.002 halved every 25 "
                        "epochs, L2 1e-7, 100 epochs, best validation epoch kept; writes {fl,fr,rl,rr}.onnx, "
                        "MODEL_CARD.md, sensor_metrics.csv, metrics.json. With --corpus: one four-output network of "
                        "the --model family on a 'rig corpus' folder, validated on held-back corpus scenarios; "
                        "writes OUT/MODEL.onnx (provenance and training domain in its metadata) and MODEL_CARD.md. "
                        "Needs the 'train' extra (torch).")
    src = tr.add_mutually_exclusive_group(required=True)
    src.add_argument("--data", help="dataset folder from 'rig dataset' (the thesis network, one per corner)")
    src.add_argument("--corpus", help="corpus folder from 'rig corpus': train the --model family on it, production "
                     "sensor errors on (rig/sensor/corpus_train.py); the evaluation sets' roads are excluded")
    add_corpus_options(tr)
    tr.add_argument("--out", required=True, help="model folder to write")
    tr.add_argument("--hidden", type=_hidden, default=None, help="hidden layer sizes (default 256,128, the "
                    "thesis's table; its text says 512,256,128); with --corpus the family's own (256,128), not for gru")
    tr.add_argument("--epochs", type=int, default=None,
                    help="epochs (default 100; with --corpus 16, as the shipped hybrid-ripple; gru 12)")
    tr.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    tr.add_argument("--leave-one-road-out", action="store_true",
                    help="for each road of the dataset, train the four networks on the other roads only and write "
                    "them to OUT/without-ROAD/ (for rig evaluate-comfort --set thesis --leave-one-road-out OUT)")
    tr.set_defaults(func=_cmd_train)
    ev = sub.add_parser("evaluate-sensor", help="Table 2.4 for a model folder, or its accuracy on any road",
                        description="Evaluate a virtual-sensor model folder through the ECU's ONNX runtime.")
    ev.add_argument("--out", required=True, help="output folder (sensor_metrics.csv, sensor_metrics.md, plots)")
    ev.add_argument("--models", default=None, help="model file or folder (default: the ECU's shipped model; for "
                    f"Table 2.4, without --set or --road, the thesis network {THESIS_MODEL.name}); with --set, "
                    "'kalman' scores the ECU's quarter-car filter, the physics baseline (--road scores it beside "
                    "the model)")
    ev.add_argument("--data", help="dataset folder (default: build the thesis dataset in memory)")
    ev.add_argument("--road", help="evaluate on this road instead (name or .crg); also writes road_comparison.csv "
                    "and .md, the model beside the ECU's quarter-car filter with exact signals and with production "
                    "sensor errors")
    ev.add_argument("--set", choices=("thesis", "tuning", "held-out"), default=None,
                    help="evaluate on every scenario of this road set instead (fresh passive drives; "
                    "sensor_metrics.csv with model, set, scenario, corner, rmse, r2, in_sample)")
    ev.add_argument("--variants", nargs="+", choices=("nominal", "noise", "payload", "tyre"), default=None,
                    help="with --set or --road: the car and sensors to drive it with: nominal, noise (production "
                    "sensor errors, plant/sensor_profiles.py), payload (+250 kg), tyre (stiffness -10 %%); default "
                    "all with --set, nominal and noise with --road (road_comparison.csv: the model beside the "
                    "ECU's quarter-car filter on each)")
    ev.add_argument("--in-loop", choices=("comfort", "balanced"), default=None, metavar="MODE",
                    help="with --set: also drive every scenario under each tuned law of MODE (comfort or balanced; "
                    "from --tuned or the shipped rig/comfort/tuned/) with this sensor in the ECU and score the "
                    "estimates it computed "
                    "(variant 'in-loop LAW' for the nominal variant, 'in-loop LAW noise', the production sensor "
                    "errors on, for the noise variant; default both; the reference car only); about 1-2 s per "
                    "drive")
    ev.add_argument("--tuned", default=None, metavar="DIR",
                    help="with --in-loop: the laws' settings from this folder (tuned_laws.json and "
                    "best_constant.json from rig tune; default the shipped rig/comfort/tuned/)")
    add_road_repeat_argument(ev)
    ev.add_argument("--speed", type=positive_float, default=None, help="speed for --road [km/h]")
    ev.add_argument("--duration", type=positive_float, default=30.0,
                    help="run length for --road [s] (default 30)")
    ev.set_defaults(func=_cmd_evaluate)
    st = sub.add_parser("sensor-study", help="the thesis's ablations (Tables 2.5-2.7) and the split by scenario",
                        description="Train the FL network on the ablation input sets (Tables 2.5, 2.6, 2.7, the "
                        "512-256-128 network, the 11-input set) and the thesis network with each of the 12 "
                        "scenarios left out in turn. Writes sensor_studies.md and .csv. Takes minutes.")
    st.add_argument("--out", required=True, help="output folder")
    st.add_argument("--data", help="dataset folder (default: build the thesis dataset in memory)")
    st.add_argument("--only", nargs="+", choices=("ablations", "scenario", "models", "baselines"),
                    default=["ablations", "scenario", "models", "baselines"],
                    help="ablations (Tables 2.5-2.7), scenario (thesis network, split by scenario), models (the "
                    "four-output, temporal and Kalman baselines on both splits), baselines (the causal Kalman "
                    "filter with true and +-10 %% parameters, and the input-free time-interpolation predictor that "
                    "shows the random split's leak; seconds, no training); default all")
    st.add_argument("--export", help="also write the trained four-output and temporal models here (ONNX)")
    st.add_argument("--epochs", type=int, default=100, help="epochs per network (default 100, as the thesis)")
    st.set_defaults(func=_cmd_study)
