"""Garbage collection at a moment the node chooses: in its idle time, not in the middle of a cycle.

Why: CPython's cyclic collector runs when a generation's allocation count passes its threshold,
wherever the program happens to be. In the ECU's cycle (`benchmarks/ecu_cycle.py`, shipped sensor) a
young-generation collection came about every 30 cycles and took about 55 us, and it landed in
whichever stage allocated the 700th object: a share of a few per cent of cycles that sets the p99.
A node that has idle time (the ECU after its command is sent, the plant while the ECU computes)
does better to run the same collections there. :class:`IdleCollector` turns the automatic collector
off and, at each :meth:`~IdleCollector.idle` call, runs the generation the automatic one would have
run by now, if any: the same thresholds (``gc.get_threshold()``), the same memory bound, at a
chosen place. Start-up objects are frozen first (``gc.freeze``), so a full collection stays short.
openpilot runs its Python control loops with the collector off for the same reason.
"""

from __future__ import annotations

import gc
import time


class IdleCollector:
    """The cyclic collector off between :meth:`start` and :meth:`stop`; :meth:`idle` runs what is due."""

    def __init__(self) -> None:
        self.collections = [0, 0, 0]
        """Collections run by :meth:`idle`, by generation."""
        self.time_s = 0.0
        """Their total duration [s]."""
        self._was_enabled: bool | None = None

    @property
    def active(self) -> bool:
        return self._was_enabled is not None

    def start(self) -> IdleCollector:
        """Collect and freeze what start-up left, then turn automatic collection off (idempotent)."""
        if self._was_enabled is None:
            gc.collect()
            gc.freeze()  # start-up objects leave the collector's view: no long full collections mid-run
            self._was_enabled = gc.isenabled()
            gc.disable()
        return self

    def stop(self) -> None:
        """Automatic collection back as it was before :meth:`start`.

        The collector that turned it off also unfreezes (``gc.unfreeze``): a process that runs many nodes one
        after another (a test session, a worker) would otherwise keep every object frozen at each start out
        of the collector's reach for good.
        """
        if self._was_enabled:
            gc.unfreeze()
            gc.enable()
        self._was_enabled = None

    def __enter__(self) -> IdleCollector:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def due(self) -> int | None:
        """The generation the automatic collector would collect now, or None.

        As CPython's own rule: the oldest generation whose count has passed its threshold, once the
        youngest's has (a generation's count is the collections of the one below it since its own).
        CPython also puts a full collection off until the objects new to the oldest generation are a
        quarter of it; that count cannot be read from Python, and after the freeze a full collection
        is short anyway (28 us at the end of a 30000-step plant run that kept its record, against 81 ms
        for the same heap unfrozen).
        """
        counts, thresholds = gc.get_count(), gc.get_threshold()
        if thresholds[0] == 0 or counts[0] <= thresholds[0]:
            return None
        for gen in (2, 1):
            if counts[gen] > thresholds[gen]:
                return gen
        return 0

    def idle(self) -> int | None:
        """Run the collection that is due (see :meth:`due`), if the collector is active; its generation."""
        if self._was_enabled is None:
            return None
        gen = self.due()
        if gen is not None:
            t0 = time.perf_counter()
            gc.collect(gen)
            self.time_s += time.perf_counter() - t0
            self.collections[gen] += 1
        return gen

    def summary(self) -> dict[str, float]:
        """The collections run in idle time, for a node's ``--summary-json``."""
        return {"gc_idle_collections": float(sum(self.collections)), "gc_idle_time_ms": 1000.0 * self.time_s}
