"""Sending several frames at once where the bus can: one system call for a step's frames.

python-can has no batch send. The rig's hub client (:class:`dbc.bus.remote_client.RemoteBusClient`) and
the reconnecting wrapper offer ``send_many``; any other bus gets its frames one ``send`` at a time, in
order, so a node written against :func:`send_all` runs on every interface.
"""

from __future__ import annotations

from collections.abc import Sequence

import can

__all__ = ["send_all"]


def send_all(bus: can.BusABC, msgs: Sequence[can.Message]) -> None:
    """Send ``msgs`` in order: as one write if ``bus`` has ``send_many``, else frame by frame."""
    many = getattr(bus, "send_many", None)
    if many is not None:
        many(msgs)
        return
    for msg in msgs:
        bus.send(msg)
