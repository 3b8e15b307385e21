"""Where the ECU's cycle spends its time: p50, p99 and max per stage, in one process, no transport.

    python benchmarks/ecu_cycle.py [--steps 3000] [--model ecu/models/hybrid-ripple] [--controller skyhook-linear]
                                   [--sleep-ms 9 [--warm-lead-ms 1]]

The plant simulates the cleats road at 20 km/h and encodes its frames exactly as the plant node does;
each frame is handed to the ECU node's ``handle`` (the function its receive loop calls), and the command
goes back into the plant. Nothing else runs, so the figures are the ECU's own cost per cycle:

- ``decode``: the step's input frames before the sync (E2E check, decode, input monitors), summed;
- ``sync -> command``: from the step-sync frame's arrival to the encoded damper command (what the
  plant waits for), with its parts ``checks`` (monitors' tick, plausibility), ``derived`` (the ECU's
  own inputs: last command, quarter-car filter), ``sensor`` (ONNX), ``guard`` (domain guard),
  ``control`` (the law) and ``encode`` (the three output frames, command first);
- ``whole cycle``: ``decode`` + the sync frame's handling + all three output frames.

A stage's time includes the timer's own overhead (about 0.1 us per call, measured and printed).
Garbage collection runs as in ``ecu run``: automatic collection off, each collection that is due run
once the cycle's outputs are sent (``EcuNode.collector``, common/idle_gc.py).

With ``--sleep-ms`` the benchmark sleeps before each cycle's frames, as the ECU process does between
cycles in real time, so every cycle starts with cold caches; ``--warm-lead-ms`` then runs the node's
warm-up (``EcuNode.warm``, ecu/cycle_warmup.py) that long before the frames, as ``ecu run`` does.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common.cli import milliseconds  # noqa: E402
from dbc.contract import load_contract  # noqa: E402
from ecu.controllers import load_controller_params  # noqa: E402
from ecu.core import EcuCore  # noqa: E402
from ecu.node import SYNC_MESSAGE, EcuNode  # noqa: E402
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor  # noqa: E402
from plant.can_node import PlantNode  # noqa: E402
from plant.roads.registry import make_road, road_length_for  # noqa: E402
from plant.scenario import Scenario  # noqa: E402
from plant.simulator import Simulator  # noqa: E402
from rig.comfort.tuned import load_tuned  # noqa: E402
from tests.collector_bus import CollectorBus  # noqa: E402

_now = time.perf_counter_ns


def _timed(times: dict[str, list[int]], name: str, fn):
    """``fn`` wrapped so each call's duration in ns is appended to ``times[name]`` (per cycle, summed)."""
    def wrapper(*args, **kwargs):
        t0 = _now()
        try:
            return fn(*args, **kwargs)
        finally:
            times[name][-1] += _now() - t0
    return wrapper


def _untimed(times: dict[str, list[int]], stages: tuple[str, ...], fn) -> None:
    """Call ``fn`` with every stage's time going to a scratch entry (the warm-up runs the wrapped law too)."""
    for name in stages:
        times[name].append(0)
    try:
        fn()
    finally:
        for name in stages:
            times[name].pop()


def run(steps: int, model: str, controller: str, sleep_s: float = 0.0,
        warm_lead_s: float = 0.0) -> tuple[dict[str, np.ndarray], float]:
    contract = load_contract()
    sensor = VirtualSensor.load(model)
    tuned = load_tuned()
    params = (tuned.params(controller, "comfort") if controller in tuned.laws
              else load_controller_params(None, controller))
    core = EcuCore(sensor, controller, params)
    plant_bus, ecu_bus = CollectorBus(), CollectorBus()
    ecu = EcuNode(core, ecu_bus, contract, warm_lead_s=warm_lead_s)  # keeps what its warm-up replays
    duration_s = steps / 100 + 1
    sim = Simulator(make_road("cleats", length_m=road_length_for(20.0, duration_s)),
                    Scenario(speed_kmh=20.0, duration_s=duration_s, damper_mode="semi-active"))
    plant = PlantNode(sim, plant_bus, contract, keep_rows=False)
    stages = ("decode", "checks", "derived", "sensor", "guard", "control", "encode", "sync -> command", "whole cycle")
    times: dict[str, list[int]] = defaultdict(list)
    for name, owner, attr in (("checks", ecu.monitors, "tick"), ("checks", core.signal_check, "check"),
                              ("checks", core.estimate_check, "check"), ("sensor", sensor, "estimate"),
                              ("control", core, "controller"), ("encode", ecu, "_send_outputs")):
        setattr(owner, attr, _timed(times, name, getattr(owner, attr)))
    if core.derived:
        core.derived.update = _timed(times, "derived", core.derived.update)
    if core.guard is not None:
        core.guard.check = _timed(times, "guard", core.guard.check)
    command_at = [0]
    command_id = ecu._outputs.messages[0].frame_id  # the command's frame goes first
    send = ecu_bus.send

    def send_marking(msg, timeout=None):
        send(msg, timeout)
        if msg.arbitration_id == command_id:
            command_at[0] = _now()
    ecu_bus.send = send_marking
    sync_id = contract.by_name(SYNC_MESSAGE).frame_id
    ecu.collector.start()  # as EcuNode.serve: collections after the cycle's outputs, not inside it
    for k in range(steps):
        for name in stages:
            times[name].append(0)
        row = plant._step()
        plant_bus.sent.clear()
        plant._publish(row, k)
        if sleep_s:  # as in real time: the frames arrive after the ECU slept for most of a period
            if warm_lead_s:
                time.sleep(sleep_s - warm_lead_s)
                _untimed(times, stages, ecu.warm)
                time.sleep(warm_lead_s)
            else:
                time.sleep(sleep_s)
        for msg in plant_bus.sent:
            t0 = _now()
            ecu.handle(msg)
            t1 = _now()
            if msg.arbitration_id == sync_id:
                times["sync -> command"][-1] = command_at[0] - t0
                times["whole cycle"][-1] = times["decode"][-1] + (t1 - t0)
                ecu.collector.idle()
            else:
                times["decode"][-1] += t1 - t0
        for msg in ecu_bus.sent:
            cmd = plant._command(msg)
            if cmd is not None:
                plant._apply(cmd[0], cmd[1])
        ecu_bus.sent.clear()
    ecu.collector.stop()
    plant_bus.shutdown()
    ecu_bus.shutdown()
    overhead = _timer_overhead_ns()
    warm = min(100, steps // 10)  # the first cycles warm caches and the model's history
    return {name: np.asarray(times[name][warm:], dtype=float) / 1000.0 for name in stages}, overhead / 1000.0


def _timer_overhead_ns() -> float:
    noop = _timed(defaultdict(lambda: [0]), "x", lambda: None)
    t0 = _now()
    for _ in range(10000):
        noop()
    return (_now() - t0) / 10000


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="cycles (default 3000, 30 s simulated)")
    ap.add_argument("--model", default=str(SHIPPED_MODEL), help="virtual sensor (default: the shipped one)")
    ap.add_argument("--controller", default="skyhook-linear", help="control law (default skyhook-linear, tuned)")
    ap.add_argument("--sleep-ms", type=milliseconds, default=0.0, metavar="MS",
                    help="sleep this long before each cycle's frames, as the ECU does in real time (about 9 at "
                    "100 Hz): the cycle then starts with cold caches (default 0: back to back)")
    ap.add_argument("--warm-lead-ms", type=milliseconds, default=0.0, metavar="MS",
                    help="with --sleep-ms: warm the ECU's path (EcuNode.warm, as ecu run does in real time) this "
                    "long before the frames (default 0: no warm-up)")
    args = ap.parse_args()
    if args.steps < 200:
        ap.error(f"--steps {args.steps}: need at least 200 (the first 100 cycles warm up and are not counted)")
    if args.warm_lead_ms and not args.warm_lead_ms < args.sleep_ms:
        ap.error(f"--warm-lead-ms {args.warm_lead_ms:g}: needs a longer --sleep-ms (now {args.sleep_ms:g})")
    times, overhead_us = run(args.steps, args.model, args.controller, args.sleep_ms / 1000, args.warm_lead_ms / 1000)
    pause = (f", {args.sleep_ms:g} ms sleep before each cycle"
             + (f", warmed {args.warm_lead_ms:g} ms before" if args.warm_lead_ms else "") if args.sleep_ms else "")
    print(f"ECU cycle, {Path(args.model).name} + {args.controller}, {len(times['decode'])} cycles, "
          f"cleats 20 km/h{pause} (timer overhead {overhead_us:.2f} us per wrapped call)")
    print(f"{'stage':18s} {'p50':>8s} {'p99':>8s} {'max':>8s}  [us]")
    for name, t in times.items():
        if not t.any():
            continue
        print(f"{name:18s} {np.percentile(t, 50):8.1f} {np.percentile(t, 99):8.1f} {t.max():8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
