"""A python-can bus that only keeps what was sent: for driving nodes frame by frame, without a transport.

The ECU-cycle benchmark and the warm-up tests hand each frame to ``EcuNode.handle`` themselves, so the
order is exact and no thread or socket takes part in what they measure or compare.
"""

from __future__ import annotations

import can


class CollectorBus(can.BusABC):
    """``send`` appends to :attr:`sent`; nothing is ever received."""

    def __init__(self) -> None:
        super().__init__(channel="collector")
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)

    def _recv_internal(self, timeout: float | None) -> tuple[None, bool]:
        return None, False
