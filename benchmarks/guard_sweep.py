"""Is any shipped sensor, guard on, worse than the passive-equivalent damper anywhere from 5 to 100 km/h?

    python benchmarks/guard_sweep.py [--speeds 5,10,20,30,45,60,80,100] [--window 10] [--workers 2] [--csv FILE]
                                     [--oracle] [--models NAME|PATH ...]

Every road of the thesis and held-out sets at every speed of ``--speeds``; per road and speed the
passive-equivalent car (0.815 A, no ECU) and, for each model in ``ecu/models/``, the comfort mode's
tuned law with that sensor and the ECU's out-of-domain guard on (``--models`` for only some of them:
a name in ``ecu/models/`` or a model's path). Prints each model's worst
a_w ratio to passive-equivalent, how many cases are above 1.000 and 1.01, and the worst of them with
the passive-equivalent a_w (a ratio of two imperceptible numbers, below about 0.02 m/s^2, says
little). The speeds include 10-30 km/h, the edge of the thesis networks' training speeds (10-25 km/h),
where a domain check is tested hardest. ``--csv`` writes every case (model, road, speed_kmh, ratio,
pe_a_w). A measurement, not a timed test: about 7 minutes on two cores (dask.distributed, bound to
127.0.0.1).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from ecu.virtual_sensor import MODELS_DIR

LISTED = 8
"""The worst cases listed per model (the rest are counted)."""
ORACLE = "oracle"
"""The model column of ``--oracle``'s rows: the same law on the plant's true wheel velocities."""


def shipped_models() -> list[Path]:
    """Every model of ``ecu/models/``: a per-corner folder or the folder's single ONNX file."""
    out = []
    for d in sorted(p for p in MODELS_DIR.iterdir() if p.is_dir()):
        files = sorted(d.glob("*.onnx"))
        out.append(d if (d / "fl.onnx").exists() or len(files) != 1 else files[0])
    return out


def chosen_models(names: list[str] | None) -> list[Path]:
    """``--models``: each a shipped model's name (its folder in ``ecu/models/``) or a model file or folder;
    None: every shipped model. ValueError (one line) for a name that is neither."""
    shipped = shipped_models()
    if not names:
        return shipped
    by_name = {p.parent.name if p.is_file() else p.name: p for p in shipped}
    out = []
    for n in names:
        if n in by_name:
            out.append(by_name[n])
        elif Path(n).exists():
            out.append(Path(n))
        else:
            raise ValueError(f"--models {n}: neither a shipped model ({', '.join(by_name)}) nor a file or folder")
    return out


def one_road(road: str, speed: float, models: list[str], duration_s: float,
             oracle: bool = False) -> list[tuple[str, str, float, float, float]]:
    """(model, road, speed, a_w / a_w of passive-equivalent, that a_w [m/s^2]) for every model on one road;
    ``oracle``: also the law on the true wheel velocities (model ``oracle``), the law's own share of a case."""
    from rig.comfort.evaluate import score
    from rig.comfort.runs import System, passive_equivalent, simulate
    from rig.comfort.tuned import load_tuned

    tuned = load_tuned()
    law = tuned.proposed_law("comfort")
    pe = score(simulate(passive_equivalent(), road, speed, duration_s=duration_s), road, speed, "pe", None).a_w
    rows = []
    for m in models:
        res = simulate(System(law, law, params=tuned.params(law, "comfort")), road, speed, m, duration_s=duration_s)
        rows.append((Path(m).name, road, speed, score(res, road, speed, law, None).a_w / pe, pe))
    if oracle:
        res = simulate(System(law, law, oracle=True, params=tuned.params(law, "comfort")), road, speed,
                       duration_s=duration_s)
        rows.append((ORACLE, road, speed, score(res, road, speed, law, None).a_w / pe, pe))
    return rows


def _speeds(text: str) -> list[float]:
    """--speeds: positive km/h, comma-separated (argparse turns the ValueError into a one-line error)."""
    try:
        out = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': give speeds in km/h separated by commas, e.g. 5,30,60") from None
    if not out or min(out) <= 0:
        raise argparse.ArgumentTypeError(f"'{text}': every speed must be above 0 km/h")
    return out


def write_cases(path: Path, rows: list[tuple[str, str, float, float, float]]) -> None:
    """Every case as CSV, written atomically."""
    import csv

    from common.atomic_io import atomic_path

    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("model", "road", "speed_kmh", "ratio", "pe_a_w"))
        w.writerows((m, r, f"{v:g}", f"{q:.6f}", f"{a:.6f}") for m, r, v, q, a in rows)


def main() -> int:
    from dask.distributed import as_completed

    from rig.comfort.runs import LEAD_S
    from rig.comfort.sets import scenarios
    from rig.dist.cluster import dask_client

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speeds", default="5,10,20,30,45,60,80,100", type=_speeds,
                    help="km/h, comma-separated (default 5,10,20,30,45,60,80,100)")
    ap.add_argument("--window", type=float, default=10.0, help="scored seconds after the 10 s lead (default 10)")
    ap.add_argument("--workers", type=int, default=2, help="dask worker processes (default 2)")
    ap.add_argument("--csv", type=Path, metavar="FILE", help="also write every case to this CSV file")
    ap.add_argument("--oracle", action="store_true",
                    help="also run the law on the true wheel velocities (rows of model 'oracle'): where the oracle "
                         "is above 1.000 too, the law is worse than the fixed damper there, not the sensor")
    ap.add_argument("--models", nargs="+", metavar="NAME|PATH",
                    help="only these sensors: shipped models by name (e.g. hybrid-ripple) or model files or folders "
                         "(default every model in ecu/models/)")
    args = ap.parse_args()
    speeds = args.speeds
    roads = list(dict.fromkeys(sc.road for s in ("thesis", "held-out") for sc in scenarios(s)))
    try:
        models = [str(m) for m in chosen_models(args.models)]
    except ValueError as exc:
        ap.error(str(exc))
    print(f"{len(roads)} roads x {len(speeds)} speeds, models: {', '.join(Path(m).name for m in models)}", flush=True)
    with dask_client(workers=args.workers) as client:
        futs = [client.submit(one_road, r, v, models, LEAD_S + args.window, args.oracle, pure=False)
                for r in roads for v in speeds]
        for done, _ in enumerate(as_completed(futs), start=1):  # progress: one line per tenth of the cases
            if done % max(1, len(futs) // 10) == 0 or done == len(futs):
                print(f"  {done}/{len(futs)} road-speed cases", file=sys.stderr, flush=True)
        rows = [row for f in futs for row in f.result()]
    if args.csv is not None:
        write_cases(args.csv, rows)
    for name in dict.fromkeys(r[0] for r in rows):
        mine = [r for r in rows if r[0] == name]
        worst = max(mine, key=lambda r: r[3])
        over = [r for r in mine if r[3] > 1.0]
        print(f"{name}: worst a_w / passive-equivalent {worst[3]:.3f} ({worst[1]} at {worst[2]:g} km/h); "
              f"{len(over)} of {len(mine)} cases above 1.000, {sum(r[3] > 1.01 for r in mine)} above 1.01")
        for r in sorted(over, key=lambda r: -r[3])[:LISTED]:
            print(f"    {r[3]:.3f}  {r[1]} at {r[2]:g} km/h (passive-equivalent a_w {r[4]:.4f} m/s^2)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
