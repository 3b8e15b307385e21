"""Closing a python-can bus whose peer may be gone: one function both the opener and the reconnecting bus use."""

from __future__ import annotations

import contextlib
import socket

import can


def close_bus(bus: can.BusABC) -> None:
    """Shut ``bus`` down and never raise: the peer may be gone already.

    can_remote's client raises ``OSError`` from ``shutdown()`` once the hub has closed the connection,
    and then python-can retries from ``__del__`` and prints a traceback at exit. Here a failed
    shutdown still marks the bus as shut down (python-can's base-class bookkeeping) and closes its socket.
    """
    try:
        bus.shutdown()
    except Exception:
        with contextlib.suppress(Exception):
            can.BusABC.shutdown(bus)  # stops periodic tasks and sets the shut-down flag __del__ checks
        sock = getattr(bus, "socket", None)
        if isinstance(sock, socket.socket):
            with contextlib.suppress(OSError):
                sock.close()
