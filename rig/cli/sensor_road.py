"""``rig evaluate-sensor --road R --speed V``: Table 2.4's metrics on one fresh drive, and the filter beside them."""

from __future__ import annotations

import argparse
from pathlib import Path

from ecu.virtual_sensor import VirtualSensor


def evaluate_road(sensor: VirtualSensor, args: argparse.Namespace, out: Path) -> int:
    """Write and print sensor_metrics (the model, exact signals) and road_comparison (model and filter, per variant)."""
    from plant.roads.registry import make_road, road_length_for
    from rig.sensor.evaluate import score_road_drive, write_report
    from rig.sensor.road_compare import ROAD_VARIANTS, compare_drives, road_drives, write_comparison

    title = f"Virtual sensor on {args.road} at {args.speed:g} km/h"
    road = make_road(args.road, length_m=road_length_for(args.speed, args.duration), repeat=args.road_repeat)
    variants = tuple(args.variants or ROAD_VARIANTS)
    drives = road_drives(road, args.speed, args.duration, ("nominal", *variants))  # Table 2.4's drive is nominal
    rows = score_road_drive(sensor, road.name, args.speed, drives["nominal"], out)
    md = write_report(rows, out, title, model=str(args.models))
    compared = compare_drives(sensor, str(args.models), f"{road.name} at {args.speed:g} km/h",
                              {v: drives[v] for v in variants})
    comparison = write_comparison(compared, out, title)
    print(md.read_text())
    print(comparison.read_text())
    print(f"wrote {out / 'sensor_metrics.csv'}, {md}, {out / 'road_comparison.csv'} and {comparison}")
    return 0
