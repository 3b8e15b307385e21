"""The ECU as a CAN node: receive and check every frame, run a cycle, send command, status, estimates.

State from frames: the latest valid value of every signal the ECU listens to.
A cycle runs when the plant's step-sync frame arrives (lock-step, and on the
bench in real time), or, on a bus without the rig's sync (after two complete
input sets have arrived with no sync), once a fresh frame of every input
message has arrived since the last cycle. If an input's next frame arrives
before the period's sync (the sync was lost) or before the set is complete
(another input stopped), the period's cycle runs at that moment: the ECU keeps
cycling, and its monitors time the missing message out. A bad frame never
crashes the node: it is counted (CRC, counter, length, range, unknown ID) and
reported in ECU_STATUS.

Receiver checks per input message (timeout, E2E with hysteresis) are
:mod:`ecu.input_monitor`'s; the signals of an invalid message reach the core as
missing. A frame carrying one of the ECU's own IDs that the ECU did not send
(its payload is none of the last few it sent: on udp_multicast a node hears its
own echo) is another node imitating it: counted and flagged, never used.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field

import can

from common.idle_gc import IdleCollector
from dbc.bus.contract_frame import contract_frame
from dbc.codec import Receiver, Transmitter, Validity, decode, encode
from dbc.contract import Contract, MessageSpec
from ecu.core import NO_FAULT, CycleOutput, EcuCore, Fault
from ecu.cycle_latency import LatencyHistogram
from ecu.cycle_trace import CycleTrace
from ecu.cycle_warmup import WARM_LEAD_S, next_warm_at
from ecu.frames import OutputLayout
from ecu.input_monitor import InputMonitors, MonitorConfig, frame_faults

SYNC_MESSAGE = "RIG_STEP_SYNC"
"""The classic contract's step sync; on any DBC it is the other nodes' message carrying ``step``."""
SYNC_SIGNAL = "step"
SETS_BEFORE_SELF_PACING = 2
SENT_PAYLOADS_KEPT = 4
GC_FRAMES_WITHOUT_CYCLE = 200
"""Frames received without a cycle after which the due garbage collection runs anyway (a bus that carries
frames but no complete input set must not grow the heap)."""


@dataclass
class EcuStats:
    cycles: int = 0
    frames_received: int = 0
    invalid_frames: int = 0
    cycle_time_max_s: float = 0.0
    overruns: int = 0
    spoofed_frames: int = 0
    warmups: int = 0
    """Times the node warmed its path before a periodic cycle (ecu.cycle_warmup)."""
    unknown_id_frames: int = 0
    state_cycles: dict[str, int] = field(default_factory=dict)
    fault_cycles: dict[str, int] = field(default_factory=dict)
    """Cycles in which each fault flag of ECU_STATUS was set, by flag name."""
    input_to_command: LatencyHistogram = field(default_factory=LatencyHistogram)
    """From the arrival of the frame that completed a cycle to its damper command, encoded."""

    def summary(self) -> dict[str, object]:
        """Counters as integers, the longest cycle and the frame-to-command latency percentiles in
        microseconds (what ``--summary-json`` writes)."""
        out = {k: v for k, v in self.__dict__.items() if k not in ("cycle_time_max_s", "input_to_command")}
        out["state_cycles"] = dict(self.state_cycles)
        out["fault_cycles"] = dict(self.fault_cycles)
        out["cycle_time_max_us"] = round(self.cycle_time_max_s * 1e6, 1)
        out.update(self.input_to_command.summary("input_to_command"))
        return out


class EcuNode:
    """An :class:`EcuCore` on a bus."""

    def __init__(self, core: EcuCore, bus: can.BusABC, contract: Contract,
                 monitor: MonitorConfig | None = None, warm_lead_s: float = WARM_LEAD_S) -> None:
        self.core = core
        self.bus = bus
        self.contract = contract
        self.tx = Transmitter(contract)
        self.rx = Receiver(contract)
        self.own_ids = {m.frame_id for m in contract.messages_from("ECU")}
        self._outputs = OutputLayout(contract)
        sync = next((m for m in contract if m.sender != "ECU" and m.signal_or_none(SYNC_SIGNAL) is not None), None)
        self.sync_message = sync.name if sync is not None else SYNC_MESSAGE
        self.signals: dict[str, float | None] = {}
        self.required = set(core.required_signals)
        self.input_messages = {m.name for m in contract if m.frame_id not in self.own_ids
                               and self.required & set(m.signal_names)}
        self.monitors = InputMonitors({m.name: (tuple(m.signal_names), m.counter_modulus) for m in contract
                                       if m.name in self.input_messages}, monitor)
        self._sent: dict[int, deque[bytes]] = {i: deque(maxlen=SENT_PAYLOADS_KEPT) for i in self.own_ids}
        self.fresh: set[str] = set()
        self.sync_seen = False
        self.sets_without_sync = 0
        self.last_step = -1
        self.faults = Fault(0)
        self.stats = EcuStats()
        self._cycle_budget_s = core.cal.cycle_s
        self._frame_at_ns = 0
        self.warm_lead_s = warm_lead_s
        """Warm the hot path this long before a periodic cycle is due (:mod:`ecu.cycle_warmup`; 0: never)."""
        self._keep_for_warm = warm_lead_s > 0  # the last frames and outputs are kept only for the warm-up
        self._last_rx: dict[int, bytes] = {}  # the last payload of every contract frame ID received
        self._last_tx: list[tuple[MessageSpec, dict[str, float]]] = []  # the last cycle's outputs
        self._last_cycle_at: float | None = None
        self._cycle_interval: float | None = None
        self.collector = IdleCollector()
        """Garbage collection after each cycle's outputs instead of inside a cycle (common/idle_gc.py); active while
        :meth:`serve` runs."""
        self.trace: CycleTrace | None = None
        """Per step sync: the step's first frame (the hub's stamp, its receipt), the sync's receipt, the command
        encoded [s, wall clock] (``ecu run --trace``)."""
        self.report_compute_time = True
        """Put the cycle's measured compute time into ECU_STATUS.cycle_time_max (False: 0, for runs that must
        repeat to the bit, as the lock-step campaign's)."""

    def handle(self, msg: can.Message) -> CycleOutput | None:
        """Process one received frame; run and send a cycle when it completes one."""
        self._frame_at_ns = time.perf_counter_ns()
        if self.trace is not None:  # msg.timestamp: the hub's stamp, taken when it had read the frame
            self.trace.frame(msg.timestamp, time.time())
        if msg.is_error_frame or msg.is_remote_frame:
            return None
        data = bytes(msg.data)
        if msg.arbitration_id in self.own_ids and not msg.is_extended_id:
            if data not in self._sent[msg.arbitration_id]:
                self.stats.spoofed_frames += 1
                self.faults |= Fault.SPOOFED_FRAME
            return None
        self.stats.frames_received += 1
        last = None if msg.is_extended_id else self.rx.last_counter(msg.arbitration_id)
        decoded = self.rx.receive(msg.arbitration_id, data, extended=msg.is_extended_id)
        if self._keep_for_warm and decoded.name is not None:  # a contract ID: bounded, whatever the bus carries
            self._last_rx[msg.arbitration_id] = data
        accepted = self.monitors.frame(decoded, last)
        if not decoded.ok:
            self.stats.invalid_frames += 1
            self.faults |= frame_faults(decoded.validity)
            if decoded.validity & Validity.UNKNOWN_ID:
                self.stats.unknown_id_frames += 1
                self.faults |= Fault.UNKNOWN_ID
        if not accepted:
            return None
        out = None
        if decoded.name in self.fresh and self.stats.cycles > 0:
            # a second frame of an input before the period's sync (or complete set): that sync was lost,
            # or another input stopped; run the period's cycle now, so the monitors still tick
            if self.sync_seen:
                self.faults |= Fault.SYNC_LOST
            out = self.run_cycle(self.last_step + 1)
        self.signals.update(decoded.values)
        if decoded.name == self.sync_message:
            self.sync_seen = True
            if self.trace is not None:
                self.trace.synced(int(decoded.values[SYNC_SIGNAL]))
            return self.run_cycle(int(decoded.values[SYNC_SIGNAL]))
        if decoded.name in self.input_messages:
            self.fresh.add(decoded.name)
            if not self.sync_seen and self.fresh >= self.input_messages:
                # no step sync on this bus (so far): after a few complete input sets without one,
                # the arrival of the set itself paces the ECU
                self.sets_without_sync += 1
                if self.sets_without_sync > SETS_BEFORE_SELF_PACING:
                    return self.run_cycle(self.last_step + 1)
                self.fresh.clear()
        return out

    def summary(self) -> dict[str, object]:
        """What ``--summary-json`` writes: the node's counters and latencies, and the cycles the core held the
        damper's own setting because the speed was outside the law's (``law_speed_held_cycles``, ecu/law_domain.py)."""
        held = self.core.law_speed.outside_cycles if self.core.law_speed is not None else 0
        return {**self.stats.summary(), "law_speed_held_cycles": held, **self.collector.summary()}

    def run_cycle(self, step: int) -> CycleOutput:
        t0 = time.perf_counter()
        if self._last_cycle_at is not None:
            self._cycle_interval = t0 - self._last_cycle_at
        self._last_cycle_at = t0
        faults = self.faults | self.monitors.tick()
        out = self.core.cycle(self.monitors.usable(self.signals), faults)
        key = out.state.name
        self.stats.state_cycles[key] = self.stats.state_cycles.get(key, 0) + 1
        if out.faults:
            for flag in out.faults:  # the set bits only
                self.stats.fault_cycles[flag.name] = self.stats.fault_cycles.get(flag.name, 0) + 1
        elapsed = time.perf_counter() - t0
        self.stats.cycle_time_max_s = max(self.stats.cycle_time_max_s, elapsed)
        if elapsed > self._cycle_budget_s:
            self.stats.overruns += 1
        self._send_outputs(out, step, elapsed)
        self.fresh.clear()
        self.faults = Fault.OVERRUN if elapsed > self._cycle_budget_s else NO_FAULT  # shown in the next status
        self.stats.cycles += 1
        self.last_step = step
        return out

    def _send_outputs(self, out: CycleOutput, step: int, elapsed_s: float) -> None:
        cycle_time_s = elapsed_s if self.report_compute_time else 0.0
        first = True
        if self._keep_for_warm:
            self._last_tx = []
        for spec in self._outputs.messages:  # the command's frame first, built and sent before the others' values
            values = self._outputs.message_values(spec, out, step, cycle_time_s, self.stats.invalid_frames,
                                                  self.stats.overruns)
            payload = {n: values[n] for n in spec.signal_names}
            frame_id, data = self.tx.frame(spec.name, payload)
            if self._keep_for_warm:
                self._last_tx.append((spec, payload))
            if first:
                self.stats.input_to_command.add(time.perf_counter_ns() - self._frame_at_ns)
                if self.trace is not None:
                    self.trace.command_encoded()
                first = False
            self._sent[frame_id].append(data)
            self.bus.send(contract_frame(spec, data))

    def warm(self) -> None:
        """Run the pure parts of a cycle once on the last inputs and outputs, results thrown away.

        The decoders on the last frames, the network and the law (:meth:`EcuCore.warm`), the encoders on the
        last outputs: what the next cycle runs, so its code and data are in the caches when it comes.
        No counter, monitor, filter or statistic changes (:mod:`ecu.cycle_warmup`). The last frames and
        outputs are kept only by a node built with a lead (``warm_lead_s`` > 0); without one this warms the
        network and the law alone.
        """
        for frame_id, data in self._last_rx.items():
            decode(frame_id, data, last_counter=None, contract=self.contract)
        self.core.warm()
        for spec, values in self._last_tx:
            encode(spec, values, 0, strict=False)
        self.stats.warmups += 1

    def serve(self, should_stop=lambda: False, poll_s: float = 0.1) -> None:
        """Receive until ``should_stop()``; every frame goes through :meth:`handle`.

        Between periodic cycles (real time), the node wakes :attr:`warm_lead_s` before the next one is due
        and warms its path (:meth:`warm`), then waits for the frames again.
        """
        with self.collector:  # no collection inside a cycle: each one due runs once the cycle's outputs are sent
            self._serve(should_stop, poll_s)

    def _serve(self, should_stop, poll_s: float) -> None:
        period = self._cycle_budget_s
        warm_at = None
        frames_at_gc = 0
        while not should_stop():
            timeout = poll_s
            if warm_at is not None:
                wait = warm_at - time.perf_counter()
                if wait <= 0.0:
                    warm_at = None
                    self.warm()
                    continue
                timeout = min(poll_s, wait)
            msg = self.bus.recv(timeout=timeout)
            if msg is None:
                self.collector.idle()  # nothing to do: a good time
                continue
            cycles = self.stats.cycles
            self.handle(msg)
            if self.stats.cycles != cycles or self.stats.frames_received - frames_at_gc > GC_FRAMES_WITHOUT_CYCLE:
                self.collector.idle()  # the command is out: the plant steps meanwhile
                frames_at_gc = self.stats.frames_received
            if self.stats.cycles != cycles and self._last_cycle_at is not None:  # a cycle ran: when is the next?
                warm_at = next_warm_at(self._last_cycle_at, self._cycle_interval, period, self.warm_lead_s)
