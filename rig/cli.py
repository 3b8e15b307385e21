"""The ``rig`` command: the bench.

    rig scenarios             the thesis scenario matrix (roads x speeds, Table 2.2 durations)
    rig matrix --out DIR      run it offline with the passive car; Parquet per scenario + summary.csv
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from plant.cli_common import OneLineArgumentParser, run_cli
from plant.errors import PlantError
from rig.thesis_matrix import run_matrix, thesis_matrix, write_summary


def _cmd_scenarios(_args: argparse.Namespace) -> int:
    print(f"{'road':10s} {'speed [km/h]':>12s} {'duration [s]':>12s}")
    for e in thesis_matrix():
        print(f"{e.road:10s} {e.speed_kmh:12g} {e.duration_s:12g}")
    return 0


def _cmd_matrix(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    out = Path(args.out)
    entries = thesis_matrix()
    rows = []
    bar = tqdm(total=len(entries), unit="scenario", disable=args.quiet or not sys.stderr.isatty())
    try:
        for e, res in run_matrix(entries, damper_mode=args.damper, drop_first_s=args.drop):
            res.to_parquet(out / f"{e.road}_{e.speed_kmh:g}kmh.parquet")
            rows.append({"road": e.road, "speed_kmh": e.speed_kmh, "duration_s": e.duration_s, **res.summary()})
            bar.update(1)
    finally:
        bar.close()
        if rows:
            write_summary(rows, out / "summary.csv")
    if not args.quiet:
        print(f"{'road':10s} {'km/h':>5s} {'RMS az':>8s} {'min az':>8s} {'max az':>8s}  [m/s^2], "
              f"first {args.drop:g} s dropped, {args.damper} dampers")
        for r in rows:
            print(f"{r['road']:10s} {r['speed_kmh']:5g} {r['az_cog_rms_mps2']:8.3f} {r['az_cog_min_mps2']:8.2f} "
                  f"{r['az_cog_max_mps2']:8.2f}")
        print(f"wrote {len(rows)} Parquet files and {out / 'summary.csv'}")
    return 0


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineArgumentParser(prog="rig", description="The bench: scenarios, datasets, evaluation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    sub.add_parser("scenarios", help="print the thesis scenario matrix").set_defaults(func=_cmd_scenarios)
    m = sub.add_parser("matrix", help="run the thesis scenario matrix offline and write its tables",
                       description="Run the twelve thesis scenarios in-process (no bus) and write one Parquet "
                       "file per scenario plus summary.csv.")
    m.add_argument("--out", required=True, help="output folder")
    m.add_argument("--damper", choices=("passive", "semi-active"), default="passive",
                   help="damper mode (semi-active holds the fail-safe current)")
    m.add_argument("--drop", type=float, default=10.0, help="seconds dropped at the start (thesis: 10)")
    m.add_argument("--quiet", action="store_true", help="print nothing on success")
    m.set_defaults(func=_cmd_matrix)
    args = parser.parse_args(argv)
    return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(_main, argv, (PlantError,), "rig")


if __name__ == "__main__":
    sys.exit(main())
