"""The plant and the ECU in one process, with exactly the bus's quantization.

This is the reference a lock-step run over the bus must reproduce: the same
simulator steps, the same ECU cycles, and every value passed through
``decode(encode(...))`` of its DBC message, as the frames would carry it. The
sequence mirrors :meth:`plant.can_node.PlantNode.run_lockstep`: step with the
fail-safe current, then for each step publish, run the ECU, apply its command.
"""

from __future__ import annotations

import numpy as np

from dbc.codec import quantize
from dbc.contract import Contract
from ecu.core import EcuCore
from ecu.frames import command_values
from plant.can_frames import FAILSAFE_MODE, NodeFlags, command_currents, command_spec, message_values, plant_messages
from plant.sim_result import SimResult
from plant.simulator import Simulator


def run_closed_loop(sim: Simulator, core: EcuCore, contract: Contract, n_steps: int,
                    commands: list[np.ndarray] | None = None) -> SimResult:
    """``n_steps`` output periods of plant + ECU; returns the plant's truth table.

    ``commands``, if given, receives the currents applied in each period [A] (the ECU's command as the
    bus carries it, or the fail-safe current the plant falls back to), one array of four per period.
    """
    failsafe_current = np.full(4, sim.fail_safe_current_a)
    cmd_spec = command_spec(contract)
    messages = plant_messages(contract)
    in_failsafe = True
    failsafe_events = 0
    rows = [sim.step(failsafe_current)]
    if commands is not None:
        commands.append(failsafe_current.copy())
    signals: dict[str, float | None] = {}
    for k in range(n_steps - 1):
        flags = NodeFlags(step=k, sim_time_s=sim.time_s, damper_failsafe=in_failsafe,
                          failsafe_events=failsafe_events)
        for spec in messages:
            values, _ = message_values(spec, rows[-1], flags)
            signals.update(quantize(spec, values))
        out = core.cycle(signals)
        values = quantize(cmd_spec, command_values(out, k, cmd_spec))
        currents, own_setting = command_currents(values)
        if own_setting:  # as the plant node: only a fail-safe request is an event (plant/can_node.py)
            failsafe = int(values["mode"]) == FAILSAFE_MODE
            failsafe_events += 1 if failsafe and not in_failsafe else 0
            in_failsafe = failsafe
            applied = failsafe_current
        else:
            in_failsafe = False
            applied = currents
        rows.append(sim.step(applied))
        if commands is not None:
            commands.append(np.array(applied, dtype=np.float64))
    return SimResult.from_rows(np.array(rows), sim.config.dt_output_s, sim.describe())
