"""The ECU as a CAN node: receive and check every frame, run a cycle, send command, status, estimates.

State from frames: the latest valid value of every signal the ECU listens to.
A cycle runs when the plant's step-sync frame arrives (lock-step, and on the
bench in real time), or, on a bus without the rig's sync (after two complete
input sets have arrived with no sync), once a fresh frame of every input
message has arrived since the last cycle. A bad frame never
crashes the node: it is counted (CRC, counter, length, range, unknown ID) and
reported in ECU_STATUS.
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass

import can

from dbc.codec import Receiver, Transmitter, Validity
from dbc.contract import Contract
from ecu.core import CycleOutput, EcuCore, Fault
from ecu.frames import command_values, estimate_values, status_values

SYNC_MESSAGE = "RIG_STEP_SYNC"
SETS_BEFORE_SELF_PACING = 2
_FAULT_OF = {Validity.BAD_CRC: Fault.CRC, Validity.COUNTER_REPEATED: Fault.COUNTER,
             Validity.COUNTER_SKIPPED: Fault.COUNTER, Validity.BAD_LENGTH: Fault.LENGTH,
             Validity.OUT_OF_RANGE: Fault.RANGE}


@dataclass
class EcuStats:
    cycles: int = 0
    frames_received: int = 0
    invalid_frames: int = 0
    cycle_time_max_s: float = 0.0
    overruns: int = 0


class EcuNode:
    """An :class:`EcuCore` on a bus."""

    def __init__(self, core: EcuCore, bus: can.BusABC, contract: Contract) -> None:
        self.core = core
        self.bus = bus
        self.contract = contract
        self.tx = Transmitter(contract)
        self.rx = Receiver(contract)
        self.own_ids = {m.frame_id for m in contract.messages_from("ECU")}
        self.signals: dict[str, float | None] = {}
        self.required = set(core.required_signals)
        self.input_messages = {m.name for m in contract if m.frame_id not in self.own_ids
                               and self.required & set(m.signal_names)}
        self.fresh: set[str] = set()
        self.sync_seen = False
        self.sets_without_sync = 0
        self.faults = Fault(0)
        self.stats = EcuStats()
        self._cycle_budget_s = core.cal.cycle_s

    def handle(self, msg: can.Message) -> CycleOutput | None:
        """Process one received frame; run and send a cycle when it completes one."""
        if msg.arbitration_id in self.own_ids or msg.is_error_frame or msg.is_remote_frame:
            return None
        self.stats.frames_received += 1
        decoded = self.rx.receive(msg.arbitration_id, bytes(msg.data))
        if not decoded.ok:
            self.stats.invalid_frames += 1
            for flag, fault in _FAULT_OF.items():
                if decoded.validity & flag:
                    self.faults |= fault
            return None
        self.signals.update(decoded.values)
        if decoded.name == SYNC_MESSAGE:
            self.sync_seen = True
            return self.run_cycle(int(decoded.values["step"]))
        if decoded.name in self.input_messages:
            self.fresh.add(decoded.name)
            if not self.sync_seen and self.fresh >= self.input_messages:
                # no step sync on this bus (so far): after a few complete input sets without one,
                # the arrival of the set itself paces the ECU
                self.sets_without_sync += 1
                if self.sets_without_sync > SETS_BEFORE_SELF_PACING:
                    return self.run_cycle(self.stats.cycles)
                self.fresh.clear()
        return None

    def run_cycle(self, step: int) -> CycleOutput:
        t0 = time.perf_counter()
        out = self.core.cycle(self.signals, self.faults)
        elapsed = time.perf_counter() - t0
        self.stats.cycle_time_max_s = max(self.stats.cycle_time_max_s, elapsed)
        if elapsed > self._cycle_budget_s:
            self.stats.overruns += 1
        self._send_outputs(out, step, elapsed)
        self.fresh.clear()
        self.faults = Fault(0)
        self.stats.cycles += 1
        return out

    def _send(self, name: str, values: dict[str, float]) -> None:
        frame_id, data = self.tx.frame(name, values)
        self.bus.send(can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))

    def _send_outputs(self, out: CycleOutput, step: int, elapsed_s: float) -> None:
        self._send("ECU_DAMPER_CMD", command_values(out, step))
        self._send("ECU_VS_ESTIMATES", estimate_values(out))
        self._send("ECU_STATUS", status_values(out, elapsed_s, self.stats.invalid_frames, self.stats.overruns))

    def serve(self, should_stop=lambda: False, poll_s: float = 0.1) -> None:
        """Receive until ``should_stop()``; every frame goes through :meth:`handle`."""
        gc.collect()
        gc.freeze()  # start-up objects leave the collector's view: no long full collections mid-run
        while not should_stop():
            msg = self.bus.recv(timeout=poll_s)
            if msg is not None:
                self.handle(msg)
