"""CAN loop timing: end-to-end latency, lock-step speed, real-time cycle misses, wake-up lateness, log jitter.

Latency: from the plant's last frame of a cycle (the step sync) to the plant
receiving the damper command that answers it, p50 and p99, over the default
hub (separate processes, the logger attached) and over ``virtual`` (one process,
two threads). Lock-step speed: simulated time over wall time at 100 Hz. Real
time: missed cycles of the plant's wall-clock loop at 100 Hz and 500 Hz, how
late it woke for its deadlines (p50, p99, p99.9, max), and the spacing of a
10 ms message's timestamps in the candump log. Each hub run prints the share of
CPU time the hypervisor gave to other machines (steal), and the first line a
speed calibration: this shared machine's speed varies by up to 2x within minutes.

    python benchmarks/can_timing.py [--realtime-s 300] [--fast-s 60] [--lockstep-s 30] [--model shipped|test|PATH]
                                    [--busy N] [--rt-priority N] [--lockstep-only | --fd-only]

``--busy N`` runs N processes that spin on the CPU beside the bench for the whole run (the machine
"loaded", reproducibly: on 2 cores, 2 of them leave the bench no idle core).

The ECU runs the shipped virtual sensor by default (what a user's bench runs: the network, its
quarter-car filter, the preview and the guard each cycle); ``--model test`` is the crude 12-input
linear model of the test suite, which every figure before 2026-12-24 (late) was measured with.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
from pathlib import Path

import can
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from benchmarks.machine import BusyLoops, calibration_us, steal_share, steal_ticks
from dbc.contract import load_contract
from ecu.core import EcuCore
from ecu.node import EcuNode
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor
from plant.can_node import PlantNode
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sim_result import read_parquet
from plant.simulator import Simulator
from rig.bench.run import BenchOptions, run_bench
from tests.onnx_factory import wheel_speed_model

RT_PRIORITY = 0
OBSERVER_NICE = 10


FD_DBC = Path(__file__).resolve().parent.parent / "dbc" / "suspension_fd.dbc"


def over_hub(model: Path, mode: str, duration_s: float, rate_hz: float, tmp: Path, fd: bool = False) -> dict:
    """One bench run with the logger attached (candump log); the plant's summary plus the steal share.

    ``fd``: on the CAN FD contract (dbc/suspension_fd.dbc: three FD frames a cycle instead of twelve classic).
    """
    rec = tmp / f"{mode}_{rate_hz:g}{'_fd' if fd else ''}.parquet"
    steal0 = steal_ticks()
    out = run_bench(BenchOptions(road="fatigue", speed_kmh=20.0, duration_s=duration_s, mode=mode,
                                 controller="skyhook-2state", model=str(model), rate_hz=rate_hz, record=str(rec),
                                 rt_priority=RT_PRIORITY, observer_nice=OBSERVER_NICE, log=str(tmp / f"{mode}.log"),
                                 dbc=str(FD_DBC) if fd else None))
    if not out.ok:
        raise SystemExit(f"bench failed: {out}")
    node = read_parquet(rec).metadata["node"]
    node["steal_pct"] = steal_share(steal0, steal_ticks())
    # the ECU process's own share of the latency (ecu.cycle_latency): last input frame to encoded command
    node.update({k: v for k, v in (out.ecu or {}).items() if k.startswith("input_to_command_")})
    if mode == "realtime":
        node.update(log_jitter(tmp / f"{mode}.log", 1.0 / rate_hz, "PLANT_SENSORS" if fd else "PLANT_IMU_ACCEL",
                               load_contract(FD_DBC) if fd else None))
    return node


def log_jitter(log: Path, period_s: float, message: str = "PLANT_IMU_ACCEL", contract=None) -> dict[str, float]:
    """How far apart consecutive logged frames of one cyclic message are, minus its period [us]: p50, p99 and
    max of the absolute deviation (python-can software timestamps, taken in the hub when it relays)."""
    frame_id = (contract or load_contract()).by_name(message).frame_id
    stamps = np.array([m.timestamp for m in can.LogReader(str(log)) if m.arbitration_id == frame_id])
    if stamps.size < 3:
        return {}
    dev = np.abs(np.diff(stamps) - period_s) * 1e6
    return {"log_jitter_p50_us": float(np.percentile(dev, 50)), "log_jitter_p99_us": float(np.percentile(dev, 99)),
            "log_jitter_max_us": float(dev.max()), "log_frames": int(stamps.size)}


def over_virtual(model: Path, duration_s: float) -> dict:
    contract = load_contract()
    a, b = can.Bus(interface="virtual", channel="bench"), can.Bus(interface="virtual", channel="bench")
    ecu = EcuNode(EcuCore(VirtualSensor.load(model), "skyhook-2state"), b, contract)
    stop = threading.Event()
    t = threading.Thread(target=ecu.serve, kwargs={"should_stop": stop.is_set, "poll_s": 0.05})
    t.start()
    sim = Simulator(make_road("fatigue", length_m=road_length_for(20.0, duration_s)),
                    Scenario(speed_kmh=20.0, duration_s=duration_s, damper_mode="semi-active"))
    node = PlantNode(sim, a, contract)
    node.run_lockstep(round(duration_s * 100))
    stop.set()
    t.join()
    a.shutdown()
    b.shutdown()
    return node.node_summary()


def line(name: str, s: dict, simulated_s: float | None = None) -> str:
    if "latency_p50_us" in s:
        text = f"{name:44s} latency p50 {s['latency_p50_us'] / 1000:6.2f} ms  p99 {s['latency_p99_us'] / 1000:6.2f} ms"
    else:
        text = f"{name:44s} no command answered within its own cycle"
    if simulated_s:
        text += f"  {simulated_s / s['wall_time_s']:5.1f}x real time"
    if "missed_cycles" in s and not simulated_s:
        text += f"  missed {int(s['missed_cycles'])} of {int(s['steps'])} cycles"
    if "steal_pct" in s:
        text += f"  (steal {s['steal_pct']:.1f} %)"
    if "log_jitter_p99_us" in s:
        text += (f"\n{'':44s} candump log, sensor frame spacing - period: p50 {s['log_jitter_p50_us']:.0f} us, "
                 f"p99 {s['log_jitter_p99_us']:.0f} us, max {s['log_jitter_max_us']:.0f} us")
    if "input_to_command_p99_us" in s:
        text += (f"\n{'':44s} in the ECU process, last input frame to encoded command: p50 "
                 f"{s['input_to_command_p50_us']:.0f} us, p99 {s['input_to_command_p99_us']:.0f} us, "
                 f"max {s['input_to_command_max_us']:.0f} us")
    if "wake_late_p99_us" in s:
        text += (f"\n{'':44s} wake-up lateness p50 {s['wake_late_p50_us']:.0f} us, p99 {s['wake_late_p99_us']:.0f} us, "
                 f"p99.9 {s['wake_late_p999_us']:.0f} us, max {s['wake_late_max_us']:.0f} us")
    return text


def _fast(model: Path, duration_s: float, tmp: Path, results: dict, fd: bool) -> None:
    s = over_hub(model, "realtime", duration_s, 500.0, tmp, fd=fd)
    results["realtime_500_fd" if fd else "realtime_500"] = s
    rate = s["missed_cycles"] / max(s["steps"], 1)
    bus = "CAN FD" if fd else "classic CAN"
    print(line(f"real time, hub, 500 Hz, {bus}, {duration_s:g} s", s) + f"  (miss rate {100 * rate:.3f} %)",
          flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realtime-s", type=float, default=300.0, help="real-time run at 100 Hz [s] (default 300)")
    ap.add_argument("--fast-s", type=float, default=60.0, help="real-time run at 500 Hz [s] (default 60)")
    ap.add_argument("--lockstep-s", type=float, default=30.0, help="lock-step runs [s] (default 30)")
    ap.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority of the bench processes")
    ap.add_argument("--observer-nice", type=int, default=10, help="niceness of the logger (rig run --observer-nice)")
    ap.add_argument("--model", default="shipped",
                    help="the ECU's virtual sensor: shipped (default, the ECU's default model), test (the test "
                    "suite's crude linear model, as the figures before 2026-12-24) or a model file or folder")
    ap.add_argument("--skip-lockstep", action="store_true", help="only the real-time runs")
    ap.add_argument("--lockstep-only", action="store_true", help="only the two lock-step rows at 100 Hz")
    ap.add_argument("--busy", type=int, default=0, metavar="N",
                    help="N processes spinning on the CPU beside the bench for the whole run (default 0)")
    ap.add_argument("--fd-only", action="store_true",
                    help="only the CAN FD rows (dbc/suspension_fd.dbc at 500 Hz: lock-step and --fast-s real time)")
    args = ap.parse_args()
    if args.busy < 0:
        ap.error(f"--busy {args.busy}: give a number of busy processes, 0 or more")
    if args.lockstep_only and (args.fd_only or args.skip_lockstep):
        ap.error("--lockstep-only runs only the lock-step rows: drop --fd-only and --skip-lockstep")
    if args.model not in ("shipped", "test") and not Path(args.model).exists():
        ap.error(f"--model {args.model}: no such file or folder (or give shipped or test)")
    global RT_PRIORITY, OBSERVER_NICE
    RT_PRIORITY, OBSERVER_NICE = args.rt_priority, args.observer_nice
    print("scheduling: " + (f"SCHED_FIFO priority {args.rt_priority}" if args.rt_priority else "normal")
          + f"; logger attached, nice {args.observer_nice}; machine: sum(range(1000)) {calibration_us():.1f} us"
          + f"; sensor: {args.model if args.model in ('shipped', 'test') else Path(args.model).name}"
          + f"; {args.busy} busy process(es) beside the bench")
    with tempfile.TemporaryDirectory() as d, BusyLoops(args.busy):
        tmp = Path(d)
        if args.model == "test":
            model = wheel_speed_model(tmp / "vs.onnx")
        else:
            model = Path(SHIPPED_MODEL) if args.model == "shipped" else Path(args.model)
        results = {}
        if args.fd_only:
            if not args.skip_lockstep:
                s = over_hub(model, "lockstep", args.lockstep_s, 500.0, tmp, fd=True)
                results["lockstep_hub_fd_500"] = s
                print(line("lock-step, hub, CAN FD, 500 Hz", s, args.lockstep_s), flush=True)
            _fast(model, args.fast_s, tmp, results, fd=True)
            print(json.dumps({k: {kk: round(vv, 1) for kk, vv in v.items()} for k, v in results.items()}))
            return
        if not args.skip_lockstep:
            s = over_hub(model, "lockstep", args.lockstep_s, 100.0, tmp)
            results["lockstep_hub"] = s
            print(line("lock-step, hub, separate processes, 100 Hz", s, args.lockstep_s), flush=True)
            s = over_virtual(model, args.lockstep_s)
            results["lockstep_virtual"] = s
            print(line("lock-step, virtual, one process, 100 Hz", s, args.lockstep_s), flush=True)
        if args.lockstep_only:
            print(json.dumps({k: {kk: round(vv, 1) for kk, vv in v.items()} for k, v in results.items()}))
            return
        s = over_hub(model, "realtime", args.realtime_s, 100.0, tmp)
        results["realtime_100"] = s
        print(line(f"real time, hub, 100 Hz, {args.realtime_s:g} s", s), flush=True)
        _fast(model, args.fast_s, tmp, results, fd=False)
        _fast(model, args.fast_s, tmp, results, fd=True)
        print(json.dumps({k: {kk: round(vv, 1) for kk, vv in v.items()} for k, v in results.items()}))


if __name__ == "__main__":
    main()
