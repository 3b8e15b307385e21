"""What the live dashboard costs a real-time bench, and how live it is.

    python benchmarks/dashboard_load.py [--duration 60] [--rounds 2]

Runs ``rig up`` on the cleats road at 20 km/h for ``--duration`` seconds, alternately without and with
``--dashboard`` and a headless chromium page open on it (rounds interleaved, so both see the same
machine). Prints per run the plant's missed cycles and frame-to-command latency, and for the dashboard
runs the page's own measurements: updates per second and frame-to-screen latency (from the newest
frame's arrival on the dashboard's bus to the end of the redraw that shows it: ``window.dashboard``).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.machine import calibration_us, steal_share, steal_ticks  # noqa: E402
from rig.dashboard.browser import headless_chromium  # noqa: E402


def browser_cpu_s() -> float:
    """CPU seconds (user + system) used so far by every chromium process on the machine."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        name, rest = text[text.index("(") + 1:text.rindex(")")], text[text.rindex(")") + 2:].split()
        if name.startswith("chrom"):
            total += (int(rest[11]) + int(rest[12])) / tick
    return total


def _run(duration_s: float, dashboard: bool, rt_priority: int) -> dict[str, float]:
    args = [sys.executable, "-m", "rig", "up", "--road", "cleats", "--speed", "20", "--port", "0",
            "--rt-priority", str(rt_priority)]
    if dashboard:
        args += ["--dashboard", "--dashboard-port", "0"]
    steal0 = steal_ticks()
    up = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    page: dict[str, float] = {}
    try:
        first = up.stdout.readline()  # type: ignore[union-attr]
        if not first.startswith("bench up"):
            raise SystemExit(f"rig up did not start: {first}{up.stderr.read()}")  # type: ignore[union-attr]
        if dashboard:
            url = re.search(r"dashboard (http://\S+);", first).group(1)  # type: ignore[union-attr]
            with headless_chromium() as driver:
                driver.get(url)
                time.sleep(min(5.0, duration_s / 4))  # the page has loaded and its plots have filled
                cpu0, t0 = browser_cpu_s(), time.monotonic()
                time.sleep(duration_s - min(5.0, duration_s / 4))
                page["browser_cpu_pct"] = 100.0 * (browser_cpu_s() - cpu0) / (time.monotonic() - t0)
                stats = driver.execute_script("return {lat: dashboard.latencies, rate: dashboard.rateHz, "
                                              "updates: dashboard.updates, draws: dashboard.draws}")
            lat = np.asarray(stats["lat"], dtype=float)
            page = {**page, "page_hz": stats["rate"], "updates": stats["updates"], "draws": stats["draws"],
                    "screen_p50_ms": float(np.percentile(lat, 50)), "screen_p99_ms": float(np.percentile(lat, 99)),
                    "screen_max_ms": float(lat.max())}
        else:
            time.sleep(duration_s)
    finally:
        up.send_signal(signal.SIGINT)
        out, _ = up.communicate(timeout=120)
    plant = re.search(r"^plant: steps (\d+),.*missed cycles (\d+)", out, re.M)
    bus = re.search(r"^bus: frame-to-command latency p50 ([\d.]+) ms, p99 ([\d.]+) ms", out, re.M)
    if plant is None or bus is None:
        raise SystemExit(f"no plant summary in:\n{out}")
    steps, missed, p50, p99 = (float(g) for g in (*plant.groups(), *bus.groups()))
    return {"steps": steps, "missed": missed, "cmd_p50_ms": p50, "cmd_p99_ms": p99,
            "steal_pct": steal_share(steal0, steal_ticks()), **page}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds per run (default 60)")
    ap.add_argument("--rounds", type=int, default=2, help="pairs of runs, without and with (default 2)")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N",
                    help="run the bench under SCHED_FIFO priority N (rig up --rt-priority; default 0 = normal)")
    args = ap.parse_args()
    print(f"rig up, cleats 20 km/h, 100 Hz real time, {args.duration:g} s per run, {args.rounds} round(s), "
          f"rt-priority {args.rt_priority}; machine: sum(range(1000)) {calibration_us():.1f} us")
    print(f"{'dashboard':10s} {'steps':>6s} {'missed':>6s} {'cmd p50':>8s} {'cmd p99':>8s} {'page Hz':>8s} "
          f"{'screen p50':>10s} {'p99':>6s} {'max':>6s}  [ms] steal [%]  browser CPU [% of a core]")
    for _ in range(args.rounds):
        for dash in (False, True):
            r = _run(args.duration, dash, args.rt_priority)
            page = f"{'-':>8s} {'-':>10s} {'-':>6s} {'-':>6s}       {r['steal_pct']:4.1f}"
            if dash:
                page = (f"{r['page_hz']:8.1f} {r['screen_p50_ms']:10.0f} {r['screen_p99_ms']:6.0f} "
                        f"{r['screen_max_ms']:6.0f}       {r['steal_pct']:4.1f}        {r['browser_cpu_pct']:.0f}")
            print(f"{'with' if dash else 'without':10s} {r['steps']:6.0f} {r['missed']:6.0f} {r['cmd_p50_ms']:8.2f} "
                  f"{r['cmd_p99_ms']:8.2f} {page}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
