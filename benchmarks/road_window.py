"""The real-time plant's step on a lazy road: how long a step takes when it must compute road, and when not.

    python benchmarks/road_window.py [--duration 30] [--road fatigue]

A real-time plant (``plant run --duration``) builds its road lazily and keeps a 40 m window of the
effective road around the car (``plant/road_window.py``); each metre driven needs one new 1 m tile.
Two ways of stepping, at 100 and 500 Hz, 20 and 100 km/h, one process, nothing else running:

- ``in the step``: the step that moves the window computes the tile (what every step did before);
- ``prefetched``: between steps the plant computes the next tile ahead when it has the time
  (``Simulator.prefetch_road``, called with 1 ms to spare, as the real-time loop calls it with the
  time left before its next deadline), so a step finds its rows ready.

Printed per case: the step's p50, p99, p99.9 and max [us], how many tiles the steps computed, and
the longest prefetch call (the idle time one tile takes). The kernel's first call is made before
the clock starts (``Simulator.warm_up``), as the plant node does.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.machine import calibration_us
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario, SimConfig
from plant.simulator import Simulator


def run(road: str, speed_kmh: float, rate_hz: float, duration_s: float, prefetch: bool) -> dict[str, float]:
    scenario = Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active")
    sim = Simulator(make_road(road, length_m=road_length_for(speed_kmh, duration_s), lazy=True), scenario,
                    config=SimConfig(output_rate_hz=rate_hz))
    sim.warm_up()
    window = sim.road_window
    filled = window.tiles_computed
    currents = np.full(4, 0.8)
    n = int(duration_s * rate_hz) - 2
    step_s, fetch_s = np.empty(n), np.zeros(n)
    for k in range(n):
        t0 = time.perf_counter()
        sim.step(currents)
        t1 = time.perf_counter()
        step_s[k] = t1 - t0
        if prefetch:
            sim.prefetch_road(1e-3)
            fetch_s[k] = time.perf_counter() - t1
    us = step_s * 1e6
    p50, p99, p999 = np.percentile(us, [50, 99, 99.9])
    return {"p50": p50, "p99": p99, "p999": p999, "max": us.max(),
            "tiles_in_step": window.tiles_computed - window.tiles_prefetched - filled,
            "prefetched": window.tiles_prefetched, "prefetch_max_us": fetch_s.max() * 1e6}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated seconds per case (default 30)")
    ap.add_argument("--road", default="fatigue", help="road family (default fatigue: its tiles cost the most)")
    args = ap.parse_args()
    if args.duration < 5:
        ap.error(f"--duration {args.duration:g}: need at least 5 s (the window moves after about 20 m)")
    print(f"plant step on a lazy {args.road} road, {args.duration:g} s per case; machine: sum(range(1000)) "
          f"{calibration_us():.1f} us")
    print(f"{'case':34s} {'p50':>6s} {'p99':>6s} {'p99.9':>6s} {'max':>6s} [us]  tiles in steps  longest prefetch")
    for rate in (100.0, 500.0):
        for speed in (20.0, 100.0):
            for prefetch in (False, True):
                r = run(args.road, speed, rate, args.duration, prefetch)
                name = f"{rate:g} Hz, {speed:g} km/h, {'prefetched' if prefetch else 'in the step'}"
                extra = f"{r['prefetch_max_us']:8.0f} us" if prefetch else ""
                print(f"{name:34s} {r['p50']:6.0f} {r['p99']:6.0f} {r['p999']:6.0f} {r['max']:6.0f}       "
                      f"{r['tiles_in_step']:6d}        {extra}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
