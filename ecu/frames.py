"""Frames from state on the ECU side (pure): the values the ECU sends for one cycle, and in which frames.

The classic contract carries them in three messages (ECU_DAMPER_CMD, ECU_VS_ESTIMATES, ECU_STATUS),
suspension_fd.dbc in one (ECU_CONTROL): each group of values is found in whichever ECU message
carries its signals (:class:`OutputLayout`), and each ECU message gets the values it carries.
Every limit comes from the message's DBC record: estimates saturate to their signal range, the
step echo wraps like its field, counters saturate at their field's maximum. Nothing here restates a
range: a DBC with wider fields changes what goes on the bus without a change in this file.
"""

from __future__ import annotations

from dbc.contract import Contract, MessageSpec
from dbc.vocabulary import CORNERS
from ecu.core import CycleOutput

_CURRENT_SIGNALS = tuple(f"current_{c}" for c in CORNERS)
_ESTIMATE_SIGNALS = tuple((f"est_zu_dot_{c}", f"vs_valid_{c}") for c in CORNERS)


def command_values(out: CycleOutput, step: int, spec: MessageSpec) -> dict[str, float]:
    """ECU_DAMPER_CMD: mode, four currents, the step it answers (wrapped like the ``step_echo`` field)."""
    echo_span = int(spec.signal("step_echo").maximum) + 1
    cmd = {"mode": float(int(out.mode)), "step_echo": float(step % echo_span)}
    cmd.update(zip(_CURRENT_SIGNALS, out.currents_a.tolist(), strict=True))  # floats, per corner
    return cmd


def estimate_values(out: CycleOutput, spec: MessageSpec) -> dict[str, float]:
    """ECU_VS_ESTIMATES: the virtual sensor's four velocities (saturated to the DBC range) and their validity."""
    est = {}
    for (name, valid_name), v, ok in zip(_ESTIMATE_SIGNALS, out.estimates_mps.tolist(), out.estimates_valid.tolist(),
                                         strict=True):
        sig = spec.signal(name)
        est[valid_name] = 1.0 if ok else 0.0
        est[name] = min(max(v, sig.minimum), sig.maximum) if ok else 0.0  # ok: finite (np.clip's numbers)
    return est


def status_values(out: CycleOutput, cycle_time_s: float, rx_invalid: int, overruns: int,
                  spec: MessageSpec) -> dict[str, float]:
    """ECU_STATUS: state, fault flags, the cycle's compute time [us] and counters, each saturating at its field."""
    def top(name: str) -> float:
        return spec.signal(name).maximum

    return {
        "state": float(int(out.state)), "fault_flags": float(int(out.faults) & int(top("fault_flags"))),
        "cycle_time_max": float(min(round(cycle_time_s * 1e6), top("cycle_time_max"))),
        "rx_invalid": float(min(rx_invalid, top("rx_invalid"))), "overruns": float(min(overruns, top("overruns"))),
    }


def ecu_messages_needed() -> dict[str, tuple[str, ...]]:
    """The signals the ECU fills, by the classic message that carries them (what the builders above write)."""
    return {
        "ECU_DAMPER_CMD": ("mode", "step_echo", *(f"current_{c}" for c in CORNERS)),
        "ECU_VS_ESTIMATES": (*(f"est_zu_dot_{c}" for c in CORNERS), *(f"vs_valid_{c}" for c in CORNERS)),
        "ECU_STATUS": ("state", "fault_flags", "cycle_time_max", "rx_invalid", "overruns"),
    }


def _carriers(contract: Contract) -> dict[str, tuple[str, ...]]:
    """The needed signals by the ECU message of this DBC that carries each group's first signal."""
    out: dict[str, tuple[str, ...]] = {}
    for name, signals in ecu_messages_needed().items():
        spec = contract.carrier(signals[0], "ECU")
        key = spec.name if spec is not None else name
        out[key] = out.get(key, ()) + signals
    return out


class OutputLayout:
    """Which ECU message carries the command, the estimates and the status, in the order they go out."""

    def __init__(self, contract: Contract) -> None:
        self.command = contract.carrier("step_echo", "ECU") or contract.by_name("ECU_DAMPER_CMD")
        self.estimates = contract.carrier("est_zu_dot_fl", "ECU")
        self.status = contract.carrier("state", "ECU")
        # the command's frame first (the plant waits for it), then the estimates' and the status' (the classic
        # contract's order since its first version), then any other ECU message in frame-ID order
        rank = {spec.name: i for i, spec in enumerate((self.command, self.estimates, self.status)) if spec}
        self.messages: tuple[MessageSpec, ...] = tuple(sorted(
            contract.messages_from("ECU"), key=lambda m: (rank.get(m.name, len(rank)), m.frame_id)))
        groups = (("command", self.command), ("estimates", self.estimates), ("status", self.status))
        self._groups = {m.name: tuple(g for g, spec in groups if spec is not None and spec.name == m.name)
                        for m in self.messages}
        """The value groups each ECU message carries (one each in the classic contract, all three in the FD one;
        a message carrying none of the groups' first signals gets every value)."""

    def message_values(self, spec: MessageSpec, out: CycleOutput, step: int, cycle_time_s: float,
                       rx_invalid: int, overruns: int) -> dict[str, float]:
        """The values of the groups ``spec`` carries: the command's frame is built without waiting for the rest."""
        values: dict[str, float] = {}
        for group in self._groups[spec.name] or ("command", "estimates", "status"):
            if group == "command":
                values.update(command_values(out, step, self.command))
            elif group == "estimates":
                values.update(estimate_values(out, self.estimates))
            else:
                values.update(status_values(out, cycle_time_s, rx_invalid, overruns, self.status))
        return values


def check_ecu_contract(contract: Contract, required_signals: tuple[str, ...]) -> None:
    """Refuse a DBC the ECU cannot run on: its own messages and every input its sensor and law read."""
    contract.require("the ECU", _carriers(contract), signals=required_signals, sender="ECU")

