"""The bus alone: how many lock-step steps per second the hub carries with no plant and no ECU work.

    python benchmarks/hub_transport.py [--steps 3000] [--listeners 1]

A hub runs as its own process (``python -m rig.bench.hub``, as ``rig up`` starts it); an echo process
joins it and answers every 9th frame (the step sync) with 3 frames, as the ECU does; this process sends
9 frames per step like the plant and waits for the first answer. ``--listeners`` more clients join and
only read (the logger and the dashboard). Prints steps per second and the round trip p50/p99/max from
the sync to the first answer.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import can
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dbc.bus.config import BusConfig, open_bus  # noqa: E402

ECHO = """
import sys, can
sys.path.insert(0, {root!r})
from dbc.bus.config import BusConfig, open_bus
bus = open_bus(BusConfig("remote", {url!r}))
print("ready", flush=True)
answer = [can.Message(arbitration_id=0x300 + i, data=bytes(8), is_extended_id=False) for i in range(3)]
while True:
    msg = bus.recv(1.0)
    if msg is None:
        continue
    if msg.arbitration_id == 0x7FF:
        break
    if msg.arbitration_id == 0x108:
        for a in answer:
            bus.send(a)
"""

LISTEN = """
import sys
sys.path.insert(0, {root!r})
from dbc.bus.config import BusConfig, open_bus
bus = open_bus(BusConfig("remote", {url!r}))
print("ready", flush=True)
while True:
    msg = bus.recv(1.0)
    if msg is not None and msg.arbitration_id == 0x7FF:
        break
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000, help="steps (default 3000)")
    ap.add_argument("--listeners", type=int, default=1, help="read-only clients beside the echo (default 1)")
    args = ap.parse_args()
    hub = subprocess.Popen([sys.executable, "-m", "rig.bench.hub", "--port", "0"], cwd=ROOT,
                           stdout=subprocess.PIPE, text=True)
    url = hub.stdout.readline().split()[-1]  # type: ignore[union-attr]
    peers = [subprocess.Popen([sys.executable, "-c", (ECHO if i == 0 else LISTEN).format(root=str(ROOT), url=url)],
                              stdout=subprocess.PIPE, text=True) for i in range(1 + args.listeners)]
    for p in peers:
        p.stdout.readline()  # type: ignore[union-attr]
    bus = open_bus(BusConfig("remote", url))
    frames = [can.Message(arbitration_id=0x100 + i, data=bytes(8), is_extended_id=False) for i in range(9)]
    rtt = []
    try:
        t_start = time.perf_counter()
        for _ in range(args.steps):
            for f in frames:
                bus.send(f)
            t0 = time.perf_counter()
            got = 0
            while got < 3:
                msg = bus.recv(2.0)
                if msg is None:
                    raise SystemExit("no answer from the echo process within 2 s")
                if got == 0:
                    rtt.append(time.perf_counter() - t0)
                got += 1
        wall = time.perf_counter() - t_start
    finally:
        bus.send(can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False))
        for p in peers:
            p.wait(timeout=10)
        bus.shutdown()
        hub.terminate()
        hub.wait(timeout=10)
    r = np.asarray(rtt) * 1e3
    print(f"hub transport, {args.steps} steps (9 frames out, 3 back), {args.listeners} listener(s): "
          f"{args.steps / wall:.0f} steps/s ({args.steps / wall / 100:.1f}x real time at 100 Hz); sync -> first "
          f"answer p50 {np.percentile(r, 50):.2f} ms, p99 {np.percentile(r, 99):.2f} ms, max {r.max():.2f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
