"""Plant speed: one 30 s scenario at 1 kHz, and the twelve thesis scenarios together.

Prints wall-clock figures and the ratio to real time. Run with `make bench`
(or `python benchmarks/plant_speed.py`). Numba compiles on first use; the
compile time is reported separately and excluded from the per-run figures.
"""

from __future__ import annotations

import statistics
import time

from plant.roads.registry import make_road
from plant.scenario import Scenario, SimConfig
from plant.simulator import Simulator
from rig.comfort.matrix import ROAD_LENGTH_M, thesis_matrix


def main() -> None:
    t0 = time.perf_counter()
    road = make_road("fatigue", length_m=ROAD_LENGTH_M)
    sim = Simulator(road, Scenario(speed_kmh=25.0, duration_s=30.0), config=SimConfig(internal_rate_hz=1000.0))
    sim.run()
    print(f"first run incl. JIT compile / cache load: {time.perf_counter() - t0:.2f} s")

    times = []
    for _ in range(7):
        t = time.perf_counter()
        sim.run()
        times.append(time.perf_counter() - t)
    med = statistics.median(times)
    print(f"one 30 s scenario (fatigue, 25 km/h, 1 kHz RK4, 100 Hz out): median {1000 * med:.1f} ms over 7 runs, "
          f"min {1000 * min(times):.1f} ms -> {30.0 / med:.0f}x real time")

    t = time.perf_counter()
    simulated = 0.0
    for e in thesis_matrix():
        r = make_road(e.road, length_m=ROAD_LENGTH_M)
        Simulator(r, Scenario(speed_kmh=e.speed_kmh, duration_s=e.duration_s)).run()
        simulated += e.duration_s
    total = time.perf_counter() - t
    print(f"twelve thesis scenarios ({simulated:.0f} s simulated, roads built and enveloped each time): "
          f"{total:.2f} s total -> {simulated / total:.0f}x real time")


if __name__ == "__main__":
    main()
