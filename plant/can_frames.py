"""Frames from state, state from frames: the plant's side of the CAN contract (pure functions).

The DBC's signal names are the plant's channel names, so a message's values are
read straight from an output row; only the bench bookkeeping signals (step
number, fail-safe flags) come from the node. Nothing here restates a bit
position or a scale: those live in the DBC.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from dbc.codec import clamp
from dbc.contract import Contract, MessageSpec, SignalSpec
from dbc.errors import DbcError
from dbc.vocabulary import per_corner
from plant.layout import CH

SYNC_MESSAGE = "RIG_STEP_SYNC"
"""The classic contract's step sync; any DBC's is the plant message carrying ``step`` (:func:`sync_spec`)."""
COMMAND_MESSAGE = "ECU_DAMPER_CMD"
"""The classic contract's damper command; any DBC's is the ECU message carrying the currents (:func:`command_spec`)."""
CURRENT_SIGNALS = per_corner("current")
SYNC_SIGNAL = "step"
FAILSAFE_MODES = (1, 2)  # ECU_DAMPER_CMD.mode: failsafe, passive_equivalent (the plant holds its own setting)
FAILSAFE_MODE = 1
"""The one mode that is a fail-safe request (counted as a fail-safe event); mode 2, passive_equivalent, is the
ECU's choice of the damper's own setting (an untrusted sensor, a speed the law was not tuned at)."""


@dataclass(frozen=True)
class NodeFlags:
    """What the plant node adds to its frames besides the channels."""

    step: int
    sim_time_s: float
    damper_failsafe: bool
    failsafe_events: int


def sync_spec(contract: Contract) -> MessageSpec | None:
    """The plant's message carrying the step number: the sync the ECU answers (RIG_STEP_SYNC classic,
    the sensor frame itself in suspension_fd.dbc)."""
    return contract.carrier(SYNC_SIGNAL, "PLANT")


def command_spec(contract: Contract) -> MessageSpec | None:
    """The ECU's message carrying the damper currents (ECU_DAMPER_CMD classic, ECU_CONTROL in FD)."""
    return contract.carrier(CURRENT_SIGNALS[0], "ECU")


def plant_messages(contract: Contract, include_bench: bool = True) -> list[MessageSpec]:
    """The plant's messages in sending order: sensors, then truth, then the step sync last."""
    specs = [m for m in contract.messages_from("PLANT") if include_bench or not m.bench_only]
    return sorted(specs, key=lambda m: (m.signal_or_none(SYNC_SIGNAL) is not None, m.bench_only, m.frame_id))


#: Signals the node fills from its own bookkeeping, not from a channel; limits are the field's (DBC).
_BENCH_SIGNALS: dict[str, Callable[[NodeFlags, SignalSpec], float]] = {
    "step": lambda f, _sig: float(f.step),
    "sim_time": lambda f, sig: float(f.sim_time_s % sig.maximum),  # wraps like its field
    "damper_failsafe": lambda f, _sig: float(f.damper_failsafe),
    "failsafe_events": lambda f, sig: float(min(f.failsafe_events, sig.maximum)),  # saturates like its field
}


def message_values(spec: MessageSpec, row: np.ndarray, flags: NodeFlags) -> tuple[dict[str, float], int]:
    """Physical values of one message from an output row, saturated to the DBC ranges.

    Returns the values and how many of them had to be saturated (a sensor at its
    full-scale limit, as a real one would be).
    """
    values = {}
    for name in spec.signal_names:
        bench = _BENCH_SIGNALS.get(name)
        values[name] = bench(flags, spec.signal(name)) if bench else float(row[CH[name]])
    return clamp(spec, values)


def command_currents(values: Mapping[str, float]) -> tuple[np.ndarray, bool]:
    """Currents [A] of a decoded damper command and whether it asks for the damper's own setting (fail-safe or
    passive-equivalent: the plant applies its passive-equivalent current, not the bus's)."""
    currents = np.array([values[s] for s in CURRENT_SIGNALS], dtype=np.float64)
    return currents, int(values["mode"]) in FAILSAFE_MODES


def check_plant_contract(contract: Contract) -> None:
    """Refuse a DBC the plant cannot run on: it must fill every signal it sends and read the command."""
    command, sync = command_spec(contract), sync_spec(contract)
    needs = {command.name if command else COMMAND_MESSAGE: (*CURRENT_SIGNALS, "mode", "step_echo"),
             sync.name if sync else SYNC_MESSAGE: (SYNC_SIGNAL,)}
    contract.require("the plant", needs)
    for spec in plant_messages(contract):
        for name in spec.signal_names:
            if name not in CH and name not in _BENCH_SIGNALS:
                raise DbcError(f"{contract.path}: the plant has no value for signal {spec.name}.{name} "
                               "(it sends channels of plant/layout.py and its step bookkeeping only)")

