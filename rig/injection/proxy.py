"""A fault-injecting gateway between two CAN buses: every frame crosses a :class:`~rig.injection.stage.FaultStage`.

Why a proxy: the plant and the ECU stay untouched and talk CAN as before; the faults happen on the
wire between them, as on a HIL rig with a fault-insertion unit. Each bus has a python-can
:class:`can.Notifier` whose listener sends what the stage returns onto the other bus at once; a frame
due later goes to one scheduler thread (a heap and a condition variable), so a delayed frame never
holds up the frames behind it.

Fault windows are in simulated time, read from the plant's ``RIG_STEP_SYNC`` frames (``sim_time``) as
they pass, before any fault acts on them; before the first one, time is 0. The plant sends its sync
last in each step, so a step's sensor frames are judged at the previous step's time. On :meth:`FaultProxy.stop`
the proxy stops receiving, then sends every frame it still holds (reordered or delayed) at once: a
frame it accepted is never lost by stopping.
"""

from __future__ import annotations

import heapq
import itertools
import json
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import can

from common.atomic_io import atomic_path
from dbc.codec import Validity, decode
from dbc.contract import Contract, default_contract
from rig.injection.spec import FaultSpec
from rig.injection.stage import FaultStage, Output

__all__ = ["EVENTS_FORMAT", "FaultProxy", "SimClock"]

SYNC_MESSAGE = "RIG_STEP_SYNC"
SIM_TIME_SIGNAL = "sim_time"
EVENTS_FORMAT = "rig-inject-events/1"


class SimClock:
    """Simulated time as the plant states it in ``RIG_STEP_SYNC``, unwrapped past the signal's range.

    The plant sends ``sim_time`` modulo the signal's DBC maximum; a fall by more than half of
    that is a wrap, a smaller one a restarted run (the time simply goes back). Thread-safe.
    """

    def __init__(self, contract: Contract | None = None) -> None:
        self._contract = contract or default_contract()
        self._spec = self._contract.by_name(SYNC_MESSAGE)
        self._span = self._spec.signal(SIM_TIME_SIGNAL).maximum
        self._lock = threading.Lock()
        self._last: float | None = None
        self._offset = 0.0
        self._now = 0.0
        self.sync_frames = 0

    def observe(self, frame_id: int, data: bytes) -> float | None:
        """The new simulated time if this is a valid sync frame, else None."""
        if frame_id != self._spec.frame_id:
            return None
        d = decode(frame_id, data, last_counter=None, contract=self._contract)
        if d.counter is None or Validity.BAD_CRC in d.validity:
            return None
        value = d.values[SIM_TIME_SIGNAL]
        with self._lock:
            if self._last is not None and value < self._last - self._span / 2:
                self._offset += self._span
            self._last = value
            self._now = value + self._offset
            self.sync_frames += 1
            return self._now

    def now(self) -> float:
        with self._lock:
            return self._now


class _Sender:
    """Serialises sends on one bus, which the other bus's receive thread, the scheduler and stop() share.

    python-can's ``ThreadSafeBus`` does the same (a send lock; receiving stays in its own thread) but
    opens the bus itself; this wraps a bus the caller opened with :func:`dbc.bus.config.open_bus`. A
    failed send is counted, never raised into a receive thread.
    """

    def __init__(self, bus: can.BusABC) -> None:
        self.bus = bus
        self._lock = threading.Lock()
        self.sent = 0
        self.errors = 0
        self.last_error: BaseException | None = None

    def send(self, msg: can.Message) -> None:
        with self._lock:
            try:
                self.bus.send(msg)
                self.sent += 1
            except Exception as exc:  # a full queue or a closed hub must not kill the proxy
                self.errors += 1
                self.last_error = exc

    def send_frame(self, out: Output) -> None:
        self.send(can.Message(arbitration_id=out.frame_id, data=out.data, is_extended_id=False))


class _Scheduler:
    """One thread that sends frames at their due time (``time.monotonic``), earliest first."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, _Sender, Output]] = []
        self._seq = itertools.count()  # keeps equal due times in arrival order
        self._cond = threading.Condition()
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name="fault-proxy-scheduler", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def push(self, sender: _Sender, out: Output) -> None:
        with self._cond:
            heapq.heappush(self._heap, (out.due_time, next(self._seq), sender, out))
            self._cond.notify()

    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._stopping:
                    wait = self._heap[0][0] - time.monotonic() if self._heap else None
                    if wait is not None and wait <= 0:
                        break
                    self._cond.wait(wait)
                if self._stopping:
                    return
                _, _, sender, out = heapq.heappop(self._heap)
            sender.send_frame(out)  # outside the lock: a slow bus must not block push()

    def stop(self) -> int:
        """Stop the thread and send what is still pending, in due order; returns how many."""
        with self._cond:
            self._stopping = True
            self._cond.notify()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        pending = [heapq.heappop(self._heap) for _ in range(len(self._heap))]
        for _, _, sender, out in pending:
            sender.send_frame(out)
        return len(pending)


class _Direction(can.Listener):
    """The listener of one bus: its frames go through the stage onto the other bus."""

    def __init__(self, proxy: FaultProxy, name: str, stage: FaultStage, out: _Sender) -> None:
        self.proxy, self.name, self.stage, self.out = proxy, name, stage, out
        self.passed_through = 0  # remote, error, extended and FD frames: forwarded untouched

    def on_message_received(self, msg: can.Message) -> None:
        self.proxy._forward(self, msg)

    def on_error(self, exc: Exception) -> None:
        self.proxy._bus_error(self, exc)


class FaultProxy:
    """Forwards every frame between ``bus_a`` and ``bus_b``, applying the faults of each direction.

    The buses stay the caller's: the proxy never closes them. ``names`` label the two sides in the
    events file (the CLI uses ``plant`` and ``ecu``).
    """

    def __init__(self, bus_a: can.BusABC, bus_b: can.BusABC, faults_a_to_b: Sequence[FaultSpec] = (),
                 faults_b_to_a: Sequence[FaultSpec] = (), *, contract: Contract | None = None,
                 names: tuple[str, str] = ("a", "b"), poll_s: float = 0.05) -> None:
        self.contract = contract or default_contract()
        self.clock = SimClock(self.contract)
        self.names = names
        self._buses = (bus_a, bus_b)
        self._poll_s = poll_s
        self._lock = threading.Lock()  # one stage call at a time: sync frames set both stages' time
        wall = time.time()
        to_a, to_b = _Sender(bus_a), _Sender(bus_b)
        self._dirs = (
            _Direction(self, f"{names[0]}->{names[1]}", FaultStage(list(faults_a_to_b), self.contract, wall_t=wall),
                       to_b),
            _Direction(self, f"{names[1]}->{names[0]}", FaultStage(list(faults_b_to_a), self.contract, wall_t=wall),
                       to_a))
        self._scheduler = _Scheduler()
        self._notifiers: list[can.Notifier] = []
        self.error: str | None = None
        self.started_wall_time: float | None = None
        self.stopped_wall_time: float | None = None
        self.flushed_on_stop = 0

    def start(self) -> FaultProxy:
        self.started_wall_time = time.time()
        self._scheduler.start()
        for bus, direction in zip(self._buses, self._dirs, strict=True):
            self._notifiers.append(can.Notifier(bus, [direction], timeout=self._poll_s))
        return self

    def stop(self) -> None:
        """Stop receiving, then send every held or delayed frame at once. Idempotent."""
        if self.stopped_wall_time is not None:
            return
        for notifier in self._notifiers:
            notifier.stop(timeout=self._poll_s + 2.0)
        with self._lock:
            held = [(d, d.stage.flush()) for d in self._dirs]
        for d, outs in held:
            for out in outs:
                d.out.send_frame(out)
        self.flushed_on_stop = sum(len(outs) for _, outs in held) + self._scheduler.stop()
        self.stopped_wall_time = time.time()

    def __enter__(self) -> FaultProxy:
        return self.start()

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.stop()

    def sim_time(self) -> float:
        """The simulated time of the last sync frame seen (0 before the first); for the flood node."""
        return self.clock.now()

    def _forward(self, d: _Direction, msg: can.Message) -> None:
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id or msg.is_fd:
            d.passed_through += 1  # not a contract frame: no fault is defined for it
            d.out.send(msg)
            return
        t = time.monotonic()
        data = bytes(msg.data)
        sim = self.clock.observe(msg.arbitration_id, data)
        with self._lock:
            if sim is not None:
                wall = time.time()
                for x in self._dirs:
                    x.stage.set_time(sim, wall)
            outs = d.stage.process(msg.arbitration_id, data, t)
        for out in outs:
            if out.due_time > t:
                self._scheduler.push(d.out, out)
            else:
                d.out.send_frame(out)

    def _bus_error(self, d: _Direction, exc: Exception) -> None:
        side = d.name.split("->")[0]
        with self._lock:
            if self.error is None:
                self.error = f"bus {side} failed: " + " ".join(f"{type(exc).__name__}: {exc}".split())
        time.sleep(self._poll_s)  # the notifier retries; a dead bus must not spin a CPU

    def report(self, extra_faults: Sequence[dict[str, object]] = ()) -> dict[str, object]:
        """The events file's content: directions' counters and every fault's spec, windows and counters."""
        with self._lock:
            directions = {d.name: {**d.stage.counters, "passed_through": d.passed_through, "sent": d.out.sent,
                                   "send_errors": d.out.errors} for d in self._dirs}
            faults = [{"where": d.name, **entry} for d in self._dirs for entry in d.stage.report()]
        return {"format": EVENTS_FORMAT, "started_wall_time": self.started_wall_time,
                "stopped_wall_time": self.stopped_wall_time, "sim_time": self.clock.now(),
                "sync_frames": self.clock.sync_frames, "flushed_on_stop": self.flushed_on_stop,
                "error": self.error, "directions": directions, "faults": faults + list(extra_faults)}

    def write_events(self, path: str | Path, extra_faults: Sequence[dict[str, object]] = ()) -> None:
        """Write :meth:`report` as JSON, atomically (temporary file + ``os.replace``)."""
        with atomic_path(path) as tmp:
            tmp.write_text(json.dumps(self.report(extra_faults), indent=2) + "\n")
