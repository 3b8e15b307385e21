"""``rig evaluate-sensor --set NAME [--in-loop MODE [--tuned DIR]]``: per-corner metrics on a road set."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _say(text: str) -> None:
    print(f"rig evaluate-sensor: {text}", file=sys.stderr, flush=True)


def evaluate_set(args: argparse.Namespace, out: Path) -> int:
    """Fresh drives of every scenario of ``args.set`` per variant, then, with ``--in-loop``, the estimates the ECU
    computed under each tuned law of that mode (from ``--tuned`` or the shipped settings); writes and prints
    sensor_metrics.csv and .md."""
    from rig.sensor.in_loop import IN_LOOP_VARIANTS, in_loop_on_set, tuned_laws
    from rig.sensor.set_eval import KALMAN, VARIANTS, evaluate_on_set, write_set_report

    if args.road or args.data:
        _say("error: --set names its own roads: give --set, --road/--speed or --data (see 'rig evaluate-sensor "
             "--help')")
        return 2
    if args.in_loop and args.models == KALMAN:
        _say("error: --in-loop needs an ONNX model the ECU can run, not the 'kalman' baseline")
        return 2
    laws = tuned_laws(args.in_loop, args.tuned) if args.in_loop else {}  # a bad folder fails before the drives
    out.mkdir(parents=True, exist_ok=True)
    variants = tuple(args.variants or VARIANTS)
    rows = evaluate_on_set(args.models, args.set, args.duration, progress=_say, variants=variants)
    if args.in_loop:
        in_loop_variants = tuple(v for v in variants if v in IN_LOOP_VARIANTS) or ("nominal",)
        rows += in_loop_on_set(args.models, args.set, laws, args.duration, progress=_say, variants=in_loop_variants)
    md = write_set_report(rows, out)
    print(md.read_text())
    print(f"wrote {out / 'sensor_metrics.csv'} and {md}")
    return 0
