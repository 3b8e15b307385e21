"""The plant as a CAN node: simulate, broadcast the sensor frames, apply damper commands.

Two timing modes (DESIGN.md):

- lock-step: after each 10 ms step the plant sends its frames, the step-sync
  frame last, and waits for the ECU's command echoing that step before it
  integrates the next one. Deterministic, as fast as the bus allows.
- real time: steps are paced by the wall clock; the last valid command holds;
  3 cycles in a row without a valid command (none arrived, or only invalid ones:
  bad CRC or data ID, counter, length, range), or a command asking for it, put
  the dampers on their fail-safe (passive-equivalent) current, and each such
  event is counted. The record (the truth) carries, per step, whether the
  dampers were on the fail-safe current, whether the plant put them there itself
  (no usable command) and how many events there were so far. Commands outside
  the damper's current range are counted (the damper clips them).

A lock-step run whose bus reconnected (a :class:`dbc.bus.reconnecting.ReconnectingBus`
after the hub came back) publishes the waiting step again, every 0.5 s until the ECU answers:
its frames were lost, and the ECU may rejoin later than the plant. A run without a reconnect
never resends, so it stays deterministic.

The node owns the bus and the clock; the physics is :class:`plant.simulator.Simulator`
and the frame contents are the pure functions of :mod:`plant.can_frames`.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import can
import numpy as np

from common.idle_gc import IdleCollector
from dbc.bus.batch import send_all
from dbc.bus.contract_frame import contract_frame
from dbc.codec import Receiver, Transmitter, usable
from dbc.contract import Contract
from plant import layout as L
from plant.answer_spin import AnswerSpin, receive_polling
from plant.can_frames import (
    COMMAND_MESSAGE,
    FAILSAFE_MODE,
    FAILSAFE_MODES,
    NodeFlags,
    command_currents,
    command_spec,
    message_values,
    plant_messages,
)
from plant.errors import PlantError
from plant.node_record import node_record
from plant.node_stats import NodeStats
from plant.pacer import DEFAULT_SPIN_S, Pacer, SteppedPacer
from plant.sim_result import SimResult
from plant.simulator import Simulator
from plant.step_trace import StepTrace

MISSING_CYCLES_TO_FAILSAFE = 3
_AZ_COG = L.CH["az_cog"]
RESEND_S = 0.5
"""Lock-step after a reconnect: publish the waiting step again this often until the ECU answers."""


class NodeFailure(PlantError):
    """The run could not continue (no ECU answer in lock-step, bus lost)."""


class PlantNode:
    """One simulator on one bus."""

    def __init__(self, sim: Simulator, bus: can.BusABC, contract: Contract, answer_timeout_s: float = 5.0,
                 keep_rows: bool = True, spin_s: float = DEFAULT_SPIN_S, answer_spin: AnswerSpin | None = None
                 ) -> None:
        self.sim = sim
        self.bus = bus
        self.contract = contract
        self.messages = plant_messages(contract)
        self.own_ids = {m.frame_id for m in self.messages}
        command = command_spec(contract) or contract.by_name(COMMAND_MESSAGE)
        self.command_id = command.frame_id
        #: The command echoes the step modulo its ``step_echo`` field's span (the DBC's range + 1).
        self.echo_span = int(command.signal("step_echo").maximum) + 1
        self.tx = Transmitter(contract)
        self.rx = Receiver(contract)
        self.answer_timeout_s = answer_timeout_s
        self.failsafe_current = np.full(4, sim.fail_safe_current_a)
        self.current_min_a, self.current_max_a = sim.current_range_a
        #: the record's channels: all of them, or those an FMU's map feeds (:class:`plant.fmu.fmu_plant.FmuPlant`)
        self.channels: tuple[str, ...] = tuple(getattr(sim, "channels", L.CHANNELS))
        self.applied = self.failsafe_current.copy()
        self.in_failsafe = True
        self.failsafe_by_timeout = False  # the plant's own decision (no usable command), not the ECU's request
        self.command_fresh = False  # a command was applied since the last step: the plant's view of the ECU
        self.stats = NodeStats()
        self.rows: list[np.ndarray] = []
        self.failsafe_rows: list[tuple[bool, bool, int, bool]] = []
        self.applied_rows: list[np.ndarray] = []
        """The currents each step ran with [A] (FL, FR, RL, RR): what ``plant simulate --currents`` replays."""
        self.keep_rows = keep_rows  # an endless run without a record must not grow in memory
        self.spin_s = spin_s  # real time: busy-poll this long before each deadline (plant.pacer)
        self.answer_spin = answer_spin  # lock-step: poll for the answer? (None: never; see plant.answer_spin)
        self.collector = IdleCollector()  # garbage collection in the wait for the ECU (common/idle_gc.py)
        self._prefetch_road = getattr(sim, "prefetch_road", None)  # a Simulator's (an FMU plant has none)
        self._last_send_t = 0.0
        self.trace: StepTrace | None = None  # lock-step: each step's wall-clock marks (plant run --trace)
        self.on_first_step: Callable[[], None] | None = None
        """Called once, after the first step's frames are on the bus (``plant run`` prints ``STEPPING``)."""

    # ---------------------------------------------------------------- frames
    def _publish(self, row: np.ndarray, step: int) -> None:
        flags = NodeFlags(step=step, sim_time_s=self.sim.time_s, damper_failsafe=self.in_failsafe,
                          failsafe_events=self.stats.failsafe_events)
        frames = []
        for spec in self.messages:
            values, n_sat = message_values(spec, row, flags)
            self.stats.saturated_values += n_sat
            _frame_id, data = self.tx.frame(spec.name, values)
            frames.append(contract_frame(spec, data))
        if self.trace is not None:
            self.trace.encoded()
        send_all(self.bus, frames)  # one write on the hub; the step sync is last
        self.stats.frames_sent += len(frames)
        self._last_send_t = time.perf_counter()
        if self.on_first_step is not None:
            hook, self.on_first_step = self.on_first_step, None
            hook()

    def _command(self, msg: can.Message) -> tuple[np.ndarray, int, int] | None:
        """A valid damper command's (currents, mode, step echo), else None (counted if invalid)."""
        if msg.arbitration_id != self.command_id or msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            return None
        last = self.rx.last_counter(msg.arbitration_id)
        decoded = self.rx.receive(msg.arbitration_id, bytes(msg.data))
        if not usable(decoded, last):  # a command after one lost frame is still fresh and intact
            self.stats.invalid_frames += 1
            self.stats.invalid_commands += 1
            return None
        return command_currents(decoded.values)[0], int(decoded.values["mode"]), int(decoded.values["step_echo"])

    def _apply(self, currents: np.ndarray, mode: int) -> None:
        """Apply a command of ``mode`` (ECU_DAMPER_CMD.mode): the bus's currents, or the damper's own setting."""
        self.failsafe_by_timeout = False
        self.command_fresh = True
        if mode in FAILSAFE_MODES:
            # a fail-safe request is an event; passive_equivalent (mode 2) is the ECU's choice of the same setting
            if mode == FAILSAFE_MODE and not self.in_failsafe:
                self.stats.failsafe_events += 1
            self.in_failsafe = mode == FAILSAFE_MODE
            self.applied = self.failsafe_current.copy()
        else:
            self.in_failsafe = False
            if np.any((currents < self.current_min_a - 1e-9) | (currents > self.current_max_a + 1e-9)):
                self.stats.commands_outside_limits += 1  # the damper's driver clips them; a fault of the sender
            self.applied = currents
        self.stats.commands_applied += 1

    def _step(self) -> np.ndarray:
        if self.trace is not None:  # a lock-step trace's row begins with the step (its index: steps so far)
            self.trace.stepping(self.stats.steps)
        row = self.sim.step(self.applied)
        if self.trace is not None:
            self.trace.stepped()
        self.stats.az_cog_sq_sum += float(row[_AZ_COG]) ** 2
        if self.keep_rows:
            self.rows.append(row)
            self.applied_rows.append(np.array(self.applied, dtype=np.float64))
            self.failsafe_rows.append((self.in_failsafe, self.failsafe_by_timeout, self.stats.failsafe_events,
                                       self.command_fresh))
        self.command_fresh = False
        self.stats.steps += 1
        return row

    # ---------------------------------------------------------------- modes
    def run_lockstep(self, n_steps: int | None, should_stop=lambda: False) -> None:
        """Step, publish, wait for the command that echoes this step; repeat (``n_steps`` rows in all)."""
        with self.collector as collector:  # collections while the ECU computes its answer
            self._run_lockstep(n_steps, should_stop, collector)

    def _run_lockstep(self, n_steps: int | None, should_stop, collector: IdleCollector) -> None:
        t_start = time.perf_counter()
        trace = self.trace
        row = self._step()
        k = 0
        spin = self.answer_spin
        while (n_steps is None or k < n_steps - 1) and not should_stop():
            if spin is not None:
                spin.step(time.perf_counter())
            self._publish(row, k)
            collector.idle()
            deadline = time.perf_counter() + self.answer_timeout_s
            poll_until = time.perf_counter() + spin.spin_s if spin is not None and spin.spin_s else 0.0
            generation = getattr(self.bus, "generation", 0)
            resend_at = None
            while True:
                if getattr(self.bus, "generation", 0) != generation:  # reconnected: the step's frames were lost
                    generation = getattr(self.bus, "generation", 0)
                    resend_at = time.perf_counter()
                    deadline = resend_at + self.answer_timeout_s
                if resend_at is not None and time.perf_counter() >= resend_at:
                    # again every RESEND_S until answered: the ECU may rejoin the bus after the plant
                    self._publish(row, k)
                    self.stats.resends += 1
                    resend_at = time.perf_counter() + RESEND_S
                remaining = deadline - time.perf_counter()
                if resend_at is not None:
                    remaining = min(remaining, max(1e-3, resend_at - time.perf_counter()))
                if remaining <= 0:
                    raise NodeFailure(f"no valid damper command for step {k} within {self.answer_timeout_s:g} s: "
                                      "is the ECU running on the same bus?")
                msg = receive_polling(self.bus, remaining, poll_until)
                t_rx = time.time() if trace is not None else 0.0
                cmd = self._command(msg) if msg is not None else None
                if cmd is not None and cmd[2] == k % self.echo_span:
                    self.stats.latency.add(time.perf_counter() - self._last_send_t)
                    if trace is not None:  # the hub's stamp, taken when it had read the command
                        trace.answered(msg.timestamp, t_rx)
                    self._apply(cmd[0], cmd[1])
                    break
                if should_stop():
                    break
            if should_stop():
                break
            row = self._step()
            k += 1
        self.stats.wall_time_s = time.perf_counter() - t_start
        if spin is not None:
            self.stats.answer_spin = spin.summary()

    def run_realtime(self, n_steps: int | None, should_stop=lambda: False, pacer: Pacer | SteppedPacer | None = None
                     ) -> None:
        """Wall-clock pacing (:class:`plant.pacer.Pacer`); ``n_steps`` None runs until ``should_stop()``.

        ``pacer``: another clock, e.g. :class:`plant.pacer.SteppedPacer` for the same rules in simulated time
        (the lock-step fault campaign).
        """
        pacer = pacer or Pacer(self.sim.config.dt_output_s, self.spin_s, self.stats.wake_late)
        with self.collector as collector:  # collections while the ECU computes, not before a deadline
            self._run_realtime(n_steps, should_stop, pacer, collector)

    def _run_realtime(self, n_steps: int | None, should_stop, pacer: Pacer | SteppedPacer,
                      collector: IdleCollector) -> None:
        warm_up = getattr(self.sim, "warm_up", None)
        if warm_up is not None:  # the kernel's first call before the clock starts, not in cycle 0
            warm_up()
        t_start = time.perf_counter()
        pacer.start()
        missing = 0
        k = 0
        got: list[tuple[np.ndarray, bool, int] | None] = [None]

        def poll(timeout_s: float) -> bool:
            msg = self.bus.recv(timeout=timeout_s)
            if msg is None:
                return False
            cmd = self._command(msg)
            if cmd is not None:
                got[0] = cmd
                if cmd[2] == k % self.echo_span:
                    self.stats.latency.add(time.perf_counter() - self._last_send_t)
            return True

        while (n_steps is None or k < n_steps) and not should_stop():
            row = self._step()
            self._publish(row, k)
            collector.idle()
            if self._prefetch_road is not None:  # road ahead in idle time, not in a step (plant/road_window.py)
                self._prefetch_road(pacer.time_left_s())
            got[0] = None
            pacer.wait(poll)
            cmd = got[0]
            if cmd is not None:
                missing = 0
                self._apply(cmd[0], cmd[1])
            else:
                missing += 1
                if missing >= MISSING_CYCLES_TO_FAILSAFE and not self.in_failsafe:
                    self.in_failsafe = self.failsafe_by_timeout = True
                    self.applied = self.failsafe_current.copy()
                    self.stats.failsafe_events += 1
            self.stats.missed_cycles = pacer.missed
            k += 1
            self.stats.wall_time_s = time.perf_counter() - t_start

    def node_summary(self) -> dict[str, int | float]:
        """The counters (:meth:`NodeStats.summary`), without an RMS az when the plant has no az_cog channel."""
        out = self.stats.summary()
        if "az_cog" not in self.channels:
            out.pop("az_cog_rms_mps2", None)
        window = getattr(self.sim, "road_window", None)
        if window is not None:  # road computed in idle time, and in the steps that found it not ready
            out["road_tiles_prefetched"] = window.tiles_prefetched
            out["road_tiles_in_step"] = window.tiles_computed - window.tiles_prefetched
        return out

    def record(self) -> SimResult:
        """The truth of everything simulated so far (full precision, not CAN-quantized; plant/node_record.py)."""
        return node_record(self)
