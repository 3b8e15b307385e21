"""A third node on one bus that floods it: unknown IDs, or frames that imitate the damper command.

Why: a receiver must survive traffic it did not ask for. ``flood-unknown`` sends random standard IDs
the contract does not define, with random payloads (a receiver must ignore them, and its bus load
grows); ``spoof-command`` sends frames with the ``ECU_DAMPER_CMD`` ID and plausible currents, whose
E2E protection is wrong, either the CRC itself (``mode=crc``) or a CRC computed with a wrong data ID
(``mode=data-id``, as a frame meant for another message would carry). Only the E2E check can tell
them from the ECU's commands.

The frame builders are pure (seeded ``random.Random`` in, bytes out); :class:`FloodNode` owns the
thread that sends them at ``rate_hz`` while the fault's window (simulated time) is open.
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import can
from cantools.autosar.end_to_end import compute_profile2_crc

from dbc.codec import encode
from dbc.contract import CRC_SIGNAL, Contract, MessageSpec, default_contract
from rig.fault_stage import FaultWindow, fault_report, fault_rng
from rig.faults import NODE_KINDS, FaultSpec, FaultSpecError

__all__ = ["PLAUSIBLE_CURRENT_A", "SPOOF_MESSAGE", "FloodNode", "spoof_payload", "unknown_frame"]

SPOOF_MESSAGE = "ECU_DAMPER_CMD"
#: The semi-active damper's working range (DESIGN.md): spoofed currents look like real commands.
PLAUSIBLE_CURRENT_A = (0.3, 1.6)
_STANDARD_IDS = 0x800


def unknown_frame(rng: random.Random, contract: Contract) -> tuple[int, bytes]:
    """A random standard ID that the contract does not define, with 8 random bytes."""
    known = set(contract.frame_ids)
    while True:
        frame_id = rng.randrange(_STANDARD_IDS)
        if frame_id not in known:
            return frame_id, rng.randbytes(8)


def spoof_payload(spec: MessageSpec, rng: random.Random, counter: int, mode: str) -> bytes:
    """A frame of ``spec`` with plausible values and a wrong E2E protection (``mode`` crc or data-id).

    Currents (unit A) lie in :data:`PLAUSIBLE_CURRENT_A`, enumerated signals take their first value
    (the damper command's ``mode`` 0, "current"), others a random in-range value. The wrong CRC always
    fails: a different CRC byte, or a different data-ID byte, which CRC-8 always detects.
    """
    values = {}
    for s in spec.signals:
        if s.unit == "A":
            values[s.name] = rng.uniform(max(s.minimum, PLAUSIBLE_CURRENT_A[0]), min(s.maximum, PLAUSIBLE_CURRENT_A[1]))
        elif s.choices:
            values[s.name] = s.physical(s.choices[0][0])
        else:
            values[s.name] = s.physical(rng.randint(s.raw_min, s.raw_max))
    valid = encode(spec, values, counter)
    raw = spec.db_message.decode(valid, scaling=False, decode_choices=False)
    if mode == "crc":
        raw[CRC_SIGNAL[0]] ^= rng.randrange(1, 256)
    else:
        wrong_id = (spec.data_id(counter) + rng.randrange(1, 256)) & 0xFF
        raw[CRC_SIGNAL[0]] = compute_profile2_crc(valid, wrong_id)
    return bytes(spec.db_message.encode(raw, scaling=False, strict=False))


@dataclass
class _Job:
    """One flood fault: its window, generator, alive counter and what it sent."""

    spec: FaultSpec
    window: FaultWindow
    rng: random.Random
    counters: dict[str, int] = field(default_factory=lambda: {"sent": 0, "send_errors": 0, "skipped": 0})
    next_due: float = 0.0
    counter: int = 0


class FloodNode:
    """Sends the frames of flood faults on ``bus`` from its own thread, each at its ``rate_hz``.

    ``sim_time`` gives the simulated time that opens and closes the windows (the proxy's clock when
    both run in one process). A sender that falls more than ``max_backlog_s`` behind (a stalled bus)
    skips the backlog instead of bursting it, and counts the frames skipped.
    """

    def __init__(self, bus: can.BusABC, faults: Sequence[FaultSpec], *, sim_time: Callable[[], float] = lambda: 0.0,
                 contract: Contract | None = None, name: str = "flood", poll_s: float = 0.02,
                 max_backlog_s: float = 0.05) -> None:
        for spec in faults:
            if spec.kind not in NODE_KINDS:
                raise FaultSpecError(f"fault '{spec.to_text()}': a flood node sends only {', '.join(NODE_KINDS)}")
        self.bus = bus
        self.name = name
        self.contract = contract or default_contract()
        self._spoofed = self.contract.by_name(SPOOF_MESSAGE)
        self._jobs = [_Job(spec, FaultWindow(spec), fault_rng(spec)) for spec in faults]
        self._sim_time = sim_time
        self._poll_s = poll_s
        self._max_backlog_s = max_backlog_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"flood-node-{name}", daemon=True)

    def start(self) -> FloodNode:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)

    def frame(self, job: _Job) -> can.Message:
        """The next frame of one job."""
        if job.spec.kind == "flood-unknown":
            frame_id, data = unknown_frame(job.rng, self.contract)
        else:
            frame_id = self._spoofed.frame_id
            data = spoof_payload(self._spoofed, job.rng, job.counter, job.spec.mode)
            job.counter = (job.counter + 1) % self._spoofed.counter_modulus
        return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)

    def _send(self, job: _Job) -> None:
        try:
            self.bus.send(self.frame(job))
            job.counters["sent"] += 1
        except Exception:  # a full queue or a closed bus: count it and go on
            job.counters["send_errors"] += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            now, sim, wall = time.monotonic(), self._sim_time(), time.time()
            wake = now + self._poll_s
            for job in self._jobs:
                if job.window.update(sim, wall):
                    job.next_due = now
                if not job.window.active:
                    continue
                period = 1.0 / job.spec.rate_hz
                if now - job.next_due > self._max_backlog_s:
                    skipped = int((now - job.next_due) / period)
                    job.counters["skipped"] += skipped
                    job.next_due += skipped * period
                while job.next_due <= now and not self._stop.is_set():
                    self._send(job)
                    job.next_due += period
                wake = min(wake, job.next_due)
            self._stop.wait(max(0.0, wake - time.monotonic()))

    @property
    def counters(self) -> dict[str, int]:
        """Frames sent per kind (and failed sends)."""
        out: dict[str, int] = {}
        for job in self._jobs:
            out[job.spec.kind] = out.get(job.spec.kind, 0) + job.counters["sent"]
            out["send_errors"] = out.get("send_errors", 0) + job.counters["send_errors"]
        return out

    def report(self) -> list[dict[str, object]]:
        """Per fault: spec, on/off windows and counters, in the events file's shape."""
        return [{"where": self.name, **fault_report(j.spec, j.window, j.counters)} for j in self._jobs]
