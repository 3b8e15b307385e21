"""Where a lock-step step's time goes, hop by hop: the plant's and the ECU's traces joined on the step.

Why: the bus latency and the lock-step speed are sums over three processes (plant, hub, ECU), each
waking the next. The plant's trace (plant/step_trace.py) and the ECU's (ecu/cycle_trace.py) carry
wall-clock marks, and the hub's own stamp on the sync and on the command (rig/bench/relay.py stamps a
frame once it has read it, before it writes it on), so each hop's duration is a difference of two
marks, and the hops add up to the step exactly:

    plant: physics                 step_start -> stepped
    plant: encode                  stepped -> encoded (9 frames, E2E)
    plant's write to the hub       encoded -> hub_first (the write, the hub's wake-up and read, its stamp)
    hub's write to the ECU         hub_first -> first_received (the hub's writes, the ECU's wake-up, a read)
    ECU: the step's frames         first_received -> sync_received (reading, checking and decoding the
                                   frames before the sync, the step's last)
    ECU: cycle                     sync_received -> command_encoded (the sync, checks, sensor, law, encode)
    ECU's write to the hub         command_encoded -> hub_command
    hub's write to the plant       hub_command -> command_received
    plant: after the answer        command_received -> the next step_start (apply, idle collection, loop)

Every mark is ``time.time()`` on one machine, so the differences are exact up to the clock's
resolution; a hop that crosses a process boundary includes that process's wake-up.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.hop_trace import read_csv
from rig.errors import RigError

HOPS = (
    ("plant: physics", "step_start", "stepped"),
    ("plant: encode", "stepped", "encoded"),
    ("plant's write, hub wakes and reads", "encoded", "hub_first"),
    ("hub's write, ECU wakes and reads", "hub_first", "first_received"),
    ("ECU: the step's frames to the sync", "first_received", "sync_received"),
    ("ECU: cycle to the encoded command", "sync_received", "command_encoded"),
    ("ECU's write, hub wakes and reads", "command_encoded", "hub_command"),
    ("hub's write, plant wakes and reads", "hub_command", "command_received"),
    ("plant: after the answer", "command_received", "next_step_start"),
)
"""(name, from mark, to mark) in the order a step passes them."""


class TraceError(RigError, ValueError):
    """The two traces cannot be joined (no common step, or a file that is not a trace)."""


@dataclass(frozen=True)
class HopTimes:
    """Each hop's duration per joined step [s], and the whole step's."""

    steps: np.ndarray
    hops: dict[str, np.ndarray]
    step_s: np.ndarray

    def table(self) -> str:
        """p50, p99, max [us] and the share of the mean step, one line per hop and one for the step."""
        mean_step = float(np.mean(self.step_s))
        lines = [f"{'hop':38s} {'p50':>9s} {'p99':>9s} {'max':>9s}  [us]  share of the mean step",
                 *(_line(name, d, mean_step) for name, d in self.hops.items()),
                 _line("whole step", self.step_s, mean_step)]
        return "\n".join(lines) + f"\n{self.steps.size} steps joined; mean step {mean_step * 1e6:.0f} us " \
                                  f"({0.01 / mean_step:.1f}x real time at 100 Hz)"


def _line(name: str, d: np.ndarray, mean_step_s: float) -> str:
    p50, p99, top = (float(x) * 1e6 for x in (np.percentile(d, 50), np.percentile(d, 99), np.max(d)))
    return f"{name:38s} {p50:9.1f} {p99:9.1f} {top:9.1f}        {100 * float(np.mean(d)) / mean_step_s:5.1f} %"


def join(plant: dict[str, np.ndarray], ecu: dict[str, np.ndarray]) -> HopTimes:
    """The hops of every step both traces marked completely (the last step has no next start: left out)."""
    order = np.argsort(plant["step"], kind="stable")
    p = {k: v[order] for k, v in plant.items()}
    p["next_step_start"] = np.append(p["step_start"][1:], np.nan)
    steps_next_ok = np.append(np.diff(p["step"]) == 1, False)
    _, e_first = np.unique(ecu["step"], return_index=True)  # a resent step: the ECU's first answer counts
    e_steps = ecu["step"][e_first]
    common, pi, ei = np.intersect1d(p["step"], e_steps, assume_unique=False, return_indices=True)
    if common.size == 0:
        raise TraceError("the plant's and the ECU's traces have no step in common: were they taken in the same run?")
    marks = {k: v[pi] for k, v in p.items() if k != "step"}
    marks.update({k: v[e_first][ei] for k, v in ecu.items() if k != "step"})
    ok = steps_next_ok[pi] & np.all(np.isfinite(np.column_stack([marks[a] for _, a, b in HOPS] +
                                                                 [marks[b] for _, a, b in HOPS])), axis=1)
    if not ok.any():
        raise TraceError("no step was marked at every hop")
    hops = {name: (marks[b] - marks[a])[ok] for name, a, b in HOPS}
    return HopTimes(common[ok], hops, (marks["next_step_start"] - marks["step_start"])[ok])


def join_files(plant_csv: str | Path, ecu_csv: str | Path) -> HopTimes:
    """:func:`join` on ``plant run --trace`` and ``ecu run --trace`` files."""
    try:
        return join(read_csv(plant_csv), read_csv(ecu_csv))
    except KeyError as exc:
        raise TraceError(f"a trace lacks the mark {exc}: give the plant's and the ECU's trace files") from None
