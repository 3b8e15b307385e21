"""``rig evaluate-sensor --road R --speed V``: Table 2.4's metrics on one fresh drive, and the filter beside them."""

from __future__ import annotations

import argparse
from pathlib import Path

from ecu.virtual_sensor import VirtualSensor


def evaluate_road(sensor: VirtualSensor, args: argparse.Namespace, out: Path) -> int:
    """Write and print sensor_metrics (the model, exact signals) and road_comparison (model and filter, per variant)."""
    from rig.sensor.evaluate import evaluate_on_road, write_report
    from rig.sensor.road_compare import ROAD_VARIANTS, compare_on_road, write_comparison

    title = f"Virtual sensor on {args.road} at {args.speed:g} km/h"
    rows = evaluate_on_road(sensor, args.road, args.speed, args.duration, out, args.road_repeat)
    md = write_report(rows, out, title, model=str(args.models))
    compared = compare_on_road(sensor, str(args.models), args.road, args.speed, args.duration,
                               tuple(args.variants or ROAD_VARIANTS), args.road_repeat)
    comparison = write_comparison(compared, out, title)
    print(md.read_text())
    print(comparison.read_text())
    print(f"wrote {out / 'sensor_metrics.csv'}, {md}, {out / 'road_comparison.csv'} and {comparison}")
    return 0
