"""The machine's own timing floor: what a real-time loop that does nothing misses here.

    python benchmarks/machine_floor.py [--duration 20] [--rates 100,500] [--rt-priority 0]

Before a missed cycle of the bench is blamed on the bench, this says what the machine takes away
from any process. Two measurements, nothing else running but this script:

- **spin**: one thread reads the clock in a tight loop for ``--duration`` seconds and counts the gaps
  between two readings longer than 0.5 ms and 2 ms: time the CPU was given to something else (the
  hypervisor's other guests, host interrupts) although this thread never slept;
- **idle loop** per rate of ``--rates``: the plant's own pacer (``plant/pacer.py``: absolute deadlines,
  sleep until 0.3 ms before each, then poll) with no work in the cycle; its wake-up lateness and the
  cycles it missed (late by more than a period), counted exactly as the plant counts them.

``--rt-priority N`` runs the idle loops under SCHED_FIFO priority N as well (needs root or
CAP_SYS_NICE; refused in one line otherwise). A miss rate here is the floor under the bench's: no
software change in the bench goes below it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.machine import calibration_us, steal_share, steal_ticks  # noqa: E402
from plant.pacer import Pacer, lateness_summary  # noqa: E402


def spin_gaps(duration_s: float) -> dict[str, float]:
    """Gaps between consecutive clock readings of a thread that never sleeps (0.5 ms and 2 ms thresholds)."""
    gaps: list[float] = []
    now = last = time.perf_counter()
    end = now + duration_s
    while now < end:
        now = time.perf_counter()
        if now - last > 0.0005:
            gaps.append(now - last)
        last = now
    g = np.asarray(gaps) * 1e6
    return {"gaps_over_500us": float(g.size), "gaps_over_2ms": float((g > 2000).sum()),
            "gap_max_us": float(g.max()) if g.size else 0.0, "lost_ms": float(g.sum() / 1000)}


def idle_loop(rate_hz: float, duration_s: float) -> dict[str, float]:
    """The plant's pacer at ``rate_hz`` with an empty cycle: its lateness and missed cycles."""
    pacer = Pacer(1.0 / rate_hz)

    def poll(timeout_s: float) -> bool:
        if timeout_s > 0:
            time.sleep(timeout_s)
        return False

    cycles = round(duration_s * rate_hz)
    pacer.start()
    for _ in range(cycles):
        pacer.wait(poll)
    return {"cycles": float(cycles), "missed": float(pacer.missed), **lateness_summary(pacer.lateness)}


def _fifo(priority: int) -> None:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        raise SystemExit(f"error: SCHED_FIFO priority {priority} refused ({exc.strerror}); "
                         "run as root or with CAP_SYS_NICE, or drop --rt-priority") from None


def _normal() -> None:
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0, help="seconds per measurement")
    ap.add_argument("--rates", default="100,500", help="idle-loop rates [Hz], comma-separated")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N",
                    help="also run the idle loops under SCHED_FIFO priority N (0 = normal scheduling only)")
    args = ap.parse_args()
    try:
        rates = [float(r) for r in args.rates.split(",") if r.strip()]
    except ValueError:
        raise SystemExit(f"error: --rates must be numbers in Hz separated by commas, got {args.rates!r}") from None
    if args.duration <= 0 or not rates or min(rates) <= 0:
        raise SystemExit("error: --duration and every rate of --rates must be positive")
    print(f"machine floor, {args.duration:g} s per measurement; machine: sum(range(1000)) {calibration_us():.1f} us")
    s0 = steal_ticks()
    s = spin_gaps(args.duration)
    print(f"spin (never sleeps)            gaps > 0.5 ms {s['gaps_over_500us']:5.0f}, "
          f"> 2 ms {s['gaps_over_2ms']:4.0f}, "
          f"max {s['gap_max_us']:6.0f} us, {s['lost_ms']:.1f} ms lost  (steal {steal_share(s0, steal_ticks()):.1f} %)",
          flush=True)
    policies = [("normal", _normal)] + ([(f"SCHED_FIFO {args.rt_priority}", lambda: _fifo(args.rt_priority))]
                                        if args.rt_priority else [])
    for name, apply in policies:
        apply()
        for rate in rates:
            s0 = steal_ticks()
            r = idle_loop(rate, args.duration)
            print(f"idle loop {rate:5.0f} Hz, {name:14s} missed {r['missed']:4.0f} of {r['cycles']:6.0f} "
                  f"({100 * r['missed'] / r['cycles']:.3f} %), wake-up lateness p50 {r['wake_late_p50_us']:.0f}, "
                  f"p99 {r['wake_late_p99_us']:.0f}, p99.9 {r['wake_late_p999_us']:.0f}, "
                  f"max {r['wake_late_max_us']:.0f} us  (steal {steal_share(s0, steal_ticks()):.1f} %)", flush=True)
    _normal()
    return 0


if __name__ == "__main__":
    sys.exit(main())
