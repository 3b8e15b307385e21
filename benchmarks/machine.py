"""What the machine was doing while a benchmark ran: its speed now, and CPU time stolen by the hypervisor.

This is a shared virtual machine: its speed varies by up to 2x within minutes, and when the host runs
other machines' work our virtual CPUs wait (``steal`` in /proc/stat). Benchmarks print both, so a
figure can be read against the conditions it was measured in.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
import timeit
from pathlib import Path


def steal_ticks() -> tuple[int, int]:
    """(steal, total) CPU ticks from /proc/stat: time the hypervisor gave this VM's CPUs to others."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields)


def steal_share(before: tuple[int, int], after: tuple[int, int]) -> float:
    """Stolen share of all CPU time between two :func:`steal_ticks` readings [%]."""
    total = after[1] - before[1]
    return 100.0 * (after[0] - before[0]) / total if total > 0 else 0.0


def calibration_us() -> float:
    """The machine's speed now: best of 5 x 2000 runs of sum(range(1000)) [us] (8-9 us in the quietest hours
    measured, 11-15 us in other quiet ones, 20 and more when it is busy)."""
    return min(timeit.repeat("sum(range(1000))", number=2000, repeat=5)) / 2000 * 1e6


def _die_with_parent() -> None:
    """In a child before it runs: the kernel kills it when its parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    import ctypes
    import signal

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # 1: PR_SET_PDEATHSIG


class BusyLoops:
    """``count`` processes that spin on the CPU for as long as the ``with`` block runs: other work on the
    machine, made reproducible (a bench that users run beside their builds must hold its timing then).

    They run at normal priority, as a user's other work would; ``count`` 0 starts nothing. They end with
    the block, and with the benchmark if it is killed (the kernel kills them when their parent dies).
    """

    def __init__(self, count: int) -> None:
        self.count = count
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> BusyLoops:
        try:
            for _ in range(self.count):
                self.procs.append(subprocess.Popen([sys.executable, "-c", "while True: pass"],
                                                   preexec_fn=_die_with_parent))
        except BaseException:
            self.__exit__()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        for p in self.procs:
            p.kill()
        for p in self.procs:
            p.wait()
        self.procs = []
