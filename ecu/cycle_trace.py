"""The ECU's half of a lock-step step's per-hop trace (``ecu run --trace FILE``).

Why: the plant knows when it sent a step and when the answer came back (plant/step_trace.py); what
happened in between is the hub's relay out, the ECU's wake-up, its reading of the step's frames, its
cycle, and the relay back. Per step sync the ECU marks the hub's stamp on the step's first frame (taken
when the hub had read it), when the ECU had that frame, when it had the sync (the step's last frame),
and when its command was encoded; ``benchmarks/step_breakdown.py`` joins the two halves.
"""

from __future__ import annotations

import time

from common.hop_trace import HopTrace

ECU_MARKS = ("hub_first", "first_received", "sync_received", "command_encoded")
"""Per step [s, wall clock]: the hub's stamp on the step's first frame, the ECU had it, the ECU had the step
sync, its command was encoded (the mark is taken before the command's write: the hub may read and stamp it
before the write returns)."""
_HUB_FIRST, _FIRST, _SYNC, _ENCODED = range(1, len(ECU_MARKS) + 1)


class CycleTrace(HopTrace):
    """:class:`HopTrace` with the ECU's marks, named; a command is marked only in a row a sync began."""

    def __init__(self) -> None:
        super().__init__(ECU_MARKS)
        self._open = False
        self._first: tuple[float, float] | None = None  # (hub stamp, received) of the step's first frame
        self._last_received_s = 0.0

    def frame(self, hub_stamp_s: float, received_s: float) -> None:
        """Any frame the ECU received: the first one after a sync opens the next step."""
        self._last_received_s = received_s
        if self._first is None:
            self._first = (hub_stamp_s, received_s)

    def synced(self, step: int) -> None:
        """The step sync, the last frame :meth:`frame` was given, begins the row of ``step``."""
        first = self._first or (float("nan"), self._last_received_s)
        self.begin(step)
        self.mark(_HUB_FIRST, first[0])
        self.mark(_FIRST, first[1])
        self.mark(_SYNC, self._last_received_s)
        self._first = None
        self._open = True

    def command_encoded(self) -> None:
        """The command of the row's step is encoded (a cycle not begun by a sync, a lost one's, is not marked)."""
        if self._open:
            self.mark(_ENCODED, time.time())
            self._open = False
