"""``rig corpus``: the scenario corpus's command line (see :mod:`rig.corpus.build`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from common.cli import whole_number

_count = whole_number(1)


def _cmd_corpus(args: argparse.Namespace) -> int:
    from common.stop import StopFlag
    from rig.corpus.build import CorpusOptions, build_corpus

    stop = StopFlag().install()
    t0 = time.monotonic()
    tty = sys.stderr.isatty()

    def progress(n: int, total: int, row: dict) -> None:
        end = "\r" if tty else "\n"
        what = "failed" if row.get("failed") else row["file"]
        print(f"rig corpus: {n}/{total} scenarios ({time.monotonic() - t0:.0f} s), last {what}: "
              f"{row['spec']['road'].split(':')[0]} at {row['spec']['speed_kmh']:g} km/h, {row['spec']['policy']}",
              end=end, file=sys.stderr, flush=True)

    opt = CorpusOptions(out=Path(args.out), scenarios=args.scenarios, seed=args.seed, duration_s=args.duration,
                        scheduler=args.scheduler, workers=args.workers,
                        sensor=None if args.sensor is None else Path(args.sensor), distribution=args.distribution)
    manifest = build_corpus(opt, progress=None if args.quiet else progress, should_stop=stop)
    if tty and not args.quiet:
        print(file=sys.stderr)
    n = len(manifest["scenarios"])
    failed = [s for s in manifest["scenarios"] if s.get("failed")]
    if stop():
        print(f"rig corpus: stopped with {n} of {args.scenarios} scenarios in {args.out}; run the same command "
              "again to resume", file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"wrote {n - len(failed)} scenarios and {Path(args.out) / 'manifest.json'} "
              f"({time.monotonic() - t0:.1f} s)" + (f"; {len(failed)} beyond the vehicle model, listed with their "
                                                   "reason in the manifest" if failed else ""))
    return 0


def add_corpus_commands(sub: argparse._SubParsersAction) -> None:
    from common.cli import positive_float
    from rig.corpus.distribution import VERSION, VERSIONS

    p = sub.add_parser("corpus", help="simulate a seeded corpus of scenarios on dask.distributed (resumable)",
                       description="Draw N scenarios from a documented, seeded distribution (road family and "
                       "parameters, 5-100 km/h, manoeuvre, speed profile, payload, tyre stiffness, damper policy: "
                       "passive, constant or random currents, or a control law on the oracle's velocities (with "
                       "--sensor: on a virtual sensor's); see "
                       "rig/corpus/distribution.py), simulate them on a dask LocalCluster bound to 127.0.0.1 (or "
                       "--scheduler) and write DIR/scenarios/NNNNN.parquet plus DIR/manifest.json. Resumable: "
                       "run it again after Ctrl-C; the same seed gives the same corpus.")
    p.add_argument("--out", required=True, metavar="DIR", help="corpus folder")
    p.add_argument("--scenarios", type=_count, required=True, metavar="N", help="number of scenarios")
    p.add_argument("--seed", type=int, default=0, help="corpus seed (default 0)")
    p.add_argument("--duration", type=positive_float, default=20.0, help="simulated time per scenario [s] "
                   "(default 20)")
    p.add_argument("--scheduler", default=None, help="dask scheduler address (default: a LocalCluster on 127.0.0.1)")
    p.add_argument("--workers", type=_count, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--sensor", default=None, metavar="MODEL", help="run the control-law scenarios on this "
                   "virtual sensor's estimates (guard off) instead of the oracle's, so that a network trained on "
                   "the corpus sees the states a sensor's errors lead a law into; the manifest records the "
                   "model's SHA-256 and a resume needs the same one (default: the oracle)")
    p.add_argument("--distribution", type=int, choices=VERSIONS, default=VERSION,
                   help=f"which documented distribution to draw from (default {VERSION}, the shipped sensor's): 2 adds "
                   "smoother roads (ISO 8608 down to below class A, smaller waves and ridges) and paving of drawn "
                   "sett sizes and heights; measured, it lowers a sensor's error on smooth roads with sensor errors "
                   "on and costs it on the rough ones (rig/corpus/distribution.py); a resume needs the same one")
    p.add_argument("--quiet", action="store_true", help="no progress, nothing printed on success")
    p.set_defaults(func=_cmd_corpus)
