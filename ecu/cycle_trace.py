"""The ECU's half of a lock-step step's per-hop trace (``ecu run --trace FILE``).

Why: the plant knows when it sent a step and when the answer came back (plant/step_trace.py); what
happened in between is the hub's relay out, the ECU's wake-up and cycle, and the relay back. The ECU
marks, per step sync, the hub's stamp on the sync frame (taken when the hub relayed it), when the ECU
had it, and when its command frame was encoded; ``benchmarks/step_breakdown.py`` joins the two halves.
"""

from __future__ import annotations

import time

from common.hop_trace import HopTrace

ECU_MARKS = ("hub_sync", "sync_received", "command_encoded")
"""Per step [s, wall clock]: the hub's stamp on the step sync, the ECU had it, its command was encoded (the
mark is taken before the command's write: the hub may read and stamp it before the write returns)."""
_HUB, _RECEIVED, _ENCODED = range(1, len(ECU_MARKS) + 1)


class CycleTrace(HopTrace):
    """:class:`HopTrace` with the ECU's marks, named; a command is marked only in a row a sync began."""

    def __init__(self) -> None:
        super().__init__(ECU_MARKS)
        self._open = False

    def synced(self, step: int, hub_stamp_s: float, received_s: float) -> None:
        self.begin(step)
        self.mark(_HUB, hub_stamp_s)
        self.mark(_RECEIVED, received_s)
        self._open = True

    def command_encoded(self) -> None:
        """The command of the row's step is encoded (a cycle not begun by a sync, a lost one's, is not marked)."""
        if self._open:
            self.mark(_ENCODED, time.time())
            self._open = False
