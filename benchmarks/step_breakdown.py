"""Where a lock-step step's time goes: each hop's p50, p99 and max, over the hub, separate processes.

    python benchmarks/step_breakdown.py [--duration 30] [--model shipped|PATH] [--no-log] [--busy N]
                                        [--rt-priority N] [--keep DIR]

One lock-step bench run (fatigue at 20 km/h, skyhook-2state, the shipped sensor, the logger attached
unless ``--no-log``) with the plant's and the ECU's hop traces on (``plant run --trace``, ``ecu run
--trace``), joined on the step (rig/bench/hop_breakdown.py: the hops and what each holds). The first
line is the machine's speed calibration; ``--busy N`` runs N processes spinning beside the bench,
``--rt-priority N`` the bench under SCHED_FIFO (root or CAP_SYS_NICE). ``--keep DIR`` keeps the two
trace files.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.machine import BusyLoops, calibration_us
from ecu.virtual_sensor import SHIPPED_MODEL
from rig.bench.hop_breakdown import join_files
from rig.bench.run import BenchOptions, run_bench


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated time [s] (default 30)")
    ap.add_argument("--model", default="shipped", help="the ECU's sensor: shipped (default) or a model file or folder")
    ap.add_argument("--no-log", action="store_true", help="no logger on the bus")
    ap.add_argument("--busy", type=int, default=0, metavar="N", help="N busy processes beside the bench (default 0)")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N", help="SCHED_FIFO priority of the bench")
    ap.add_argument("--keep", type=Path, default=None, metavar="DIR", help="keep the trace files in DIR")
    args = ap.parse_args()
    model = str(SHIPPED_MODEL) if args.model == "shipped" else args.model
    if not Path(model).exists():
        ap.error(f"--model {args.model}: no such file or folder (or give shipped)")
    if args.busy < 0 or args.duration <= 0:
        ap.error("--busy must be 0 or more and --duration positive")
    print(f"machine: sum(range(1000)) {calibration_us():.1f} us; logger {'off' if args.no_log else 'attached'}; "
          f"{args.busy} busy process(es); scheduling "
          f"{f'SCHED_FIFO {args.rt_priority}' if args.rt_priority else 'normal'}; sensor {Path(model).name}",
          flush=True)
    with tempfile.TemporaryDirectory() as d, BusyLoops(args.busy):
        tmp = Path(d)
        traces = args.keep or tmp / "traces"
        out = run_bench(BenchOptions(road="fatigue", speed_kmh=20.0, duration_s=args.duration, mode="lockstep",
                                     controller="skyhook-2state", model=model, rt_priority=args.rt_priority,
                                     log=None if args.no_log else str(tmp / "bus.log"), trace_dir=str(traces)))
        if not out.ok:
            raise SystemExit(f"bench failed: {out}")
        print(join_files(traces / "plant_trace.csv", traces / "ecu_trace.csv").table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
