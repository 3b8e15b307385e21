"""The plant's half of a lock-step step's per-hop trace (``plant run --trace FILE``).

Why: where a step's time goes is spread over three processes (docs/can-bus.md); the plant knows when
a step began, when its physics was done, when its frames were encoded and when the answer came, and
the answering command carries the hub's stamp of when it was relayed. The ECU keeps the other half
(ecu/node.py); ``benchmarks/step_breakdown.py`` joins the two on the step.
"""

from __future__ import annotations

import time

from common.hop_trace import HopTrace

PLANT_MARKS = ("step_start", "stepped", "encoded", "hub_command", "command_received")
"""Per step [s, wall clock]: the step begins, its physics is done, its frames are encoded and their write
begins, the hub's stamp on the answering command, the command received. (The mark is taken before the
write, not after it: the hub on the other core may read and stamp the frames before the write returns.)"""
_START, _STEPPED, _ENCODED, _HUB, _RECEIVED = range(1, len(PLANT_MARKS) + 1)


class StepTrace(HopTrace):
    """:class:`HopTrace` with the plant's marks, named."""

    def __init__(self) -> None:
        super().__init__(PLANT_MARKS)

    def stepping(self, step: int) -> None:
        self.begin(step)
        self.mark(_START, time.time())

    def stepped(self) -> None:
        self.mark(_STEPPED, time.time())

    def encoded(self) -> None:
        self.mark(_ENCODED, time.time())

    def answered(self, hub_stamp_s: float, received_s: float) -> None:
        """The command of this step: the hub's stamp on it and when the plant had it [s]."""
        self.mark(_HUB, hub_stamp_s)
        self.mark(_RECEIVED, received_s)
