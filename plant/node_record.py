"""The record of a plant node's run: the truth of every step, with what the dampers ran with.

Why its own module: the node (plant/can_node.py) owns the bus and the clock; what it kept of each
step becomes a :class:`SimResult` here, the same columns in lock-step and in real time: every
channel, whether the dampers were on the fail-safe current, whether the plant put them there itself,
the fail-safe events so far, whether a command arrived for the step, and the currents applied.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from plant import layout as L
from plant.can_frames import CURRENT_SIGNALS  # the record's applied_current_fl .. columns [A]
from plant.sim_result import SimResult


def node_record(node: Any) -> SimResult:
    """The truth of everything ``node`` (a :class:`plant.can_node.PlantNode`, not imported: it imports this
    module) simulated so far (full precision, not CAN-quantized)."""
    data = np.array(node.rows) if node.rows else np.empty((0, L.N_CHANNEL))
    time_s = np.arange(1, len(node.rows) + 1) * node.sim.config.dt_output_s
    cols = {"time": time_s, **{name: data[:, L.CH[name]] for name in node.channels}}
    flags = np.array(node.failsafe_rows, dtype=np.float64).reshape(-1, 4)
    cols["damper_failsafe"], cols["failsafe_timeout"], cols["failsafe_events"], cols["command_fresh"] = flags.T
    applied = np.array(node.applied_rows, dtype=np.float64).reshape(-1, 4)
    cols.update({f"applied_{name}": applied[:, i] for i, name in enumerate(CURRENT_SIGNALS)})
    meta = {**node.sim.describe(), "node": node.node_summary()}
    return SimResult(cols, meta)
