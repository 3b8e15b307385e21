"""Graceful stop for long-running nodes: SIGINT and SIGTERM set a flag the main loop polls.

A node that is stopped this way finishes its current cycle, flushes and closes
its outputs and exits 0: stopping a node is how a run normally ends.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType


class StopFlag:
    """Set by SIGINT/SIGTERM (or by ``set()``); ``flag()`` is the ``should_stop`` callable of the loops."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal_name: str | None = None

    def install(self) -> StopFlag:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)
        return self

    def _handler(self, signum: int, _frame: FrameType | None) -> None:
        self.signal_name = signal.Signals(signum).name
        self._event.set()

    def set(self) -> None:
        self._event.set()

    @staticmethod
    def ignore_further() -> None:
        """Once a node is stopping, further SIGINT/SIGTERM are ignored: the interpreter's own shutdown
        resets Python handlers to the default, and a second signal there would turn a clean exit into a kill."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)

    def __call__(self) -> bool:
        return self._event.is_set()
