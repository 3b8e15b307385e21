"""Scheduling of the bench's processes: short slices for the time-critical ones, niced watchers."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from common.sched_slice import SHORT_SLICE_US, current_slice_us, request_short_slice
from rig.bench.launcher import OBSERVER_NICE, Bench

pytestmark = pytest.mark.skipif(current_slice_us() is None, reason="needs Linux sched_getattr")


def _in_thread(fn):
    out = []
    t = threading.Thread(target=lambda: out.append(fn()))
    t.start()
    t.join()
    return out[0]


def test_a_thread_gets_the_short_slice_and_threads_it_starts_inherit_it() -> None:
    before = current_slice_us()

    def body():
        other = request_short_slice(2000), current_slice_us()  # a known start (another test may have set it)
        ok = request_short_slice()
        child = _in_thread(current_slice_us)
        return other, ok, current_slice_us(), child

    other, ok, now, child = _in_thread(body)  # a thread of its own: the test's thread keeps its slice
    assert other == (True, 2000.0)
    assert ok and now == SHORT_SLICE_US and child == SHORT_SLICE_US
    assert current_slice_us() == before


def test_the_environment_can_keep_the_kernels_default(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RIG_DEFAULT_SLICE", "1")
    assert _in_thread(lambda: (request_short_slice(), current_slice_us())) == (False, current_slice_us())


def test_every_thread_of_the_hub_process_runs_with_the_short_slice() -> None:
    hub = subprocess.Popen([sys.executable, "-m", "rig.bench.hub", "--port", "0"], stdout=subprocess.PIPE, text=True)
    try:
        assert hub.stdout is not None and "hub listening" in hub.stdout.readline()
        tids = [int(t.name) for t in Path(f"/proc/{hub.pid}/task").iterdir()]
        assert len(tids) >= 2  # the main thread and the server's
        assert {current_slice_us(t) for t in tids} == {SHORT_SLICE_US}
    finally:
        hub.terminate()
        hub.wait(10)


def test_watchers_start_niced_and_the_others_do_not() -> None:
    code = "import os; print(os.nice(0))"
    with Bench() as bench:
        watcher = bench.start("watcher", ["-c", code], realtime=False, nice=OBSERVER_NICE)
        node = bench.start("node", ["-c", code])
        got = {c.name: int(c.lines.get(timeout=30)) for c in (watcher, node)}
    base = os.nice(0)
    assert got == {"watcher": min(19, base + OBSERVER_NICE), "node": base}
