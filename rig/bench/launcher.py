"""Start the bench's processes, wait until each is ready, run, and take everything down cleanly.

A run is hub -> logger -> ECU -> plant, each a separate OS process started with
this interpreter. Each prints one ready line; the next starts only after it.
When the plant finishes (or fails, or the user presses Ctrl-C), the others get
SIGTERM, flush their outputs and exit; whatever is left after a grace period is
killed. On Linux every child also gets PR_SET_PDEATHSIG, so even a launcher
killed with SIGKILL leaves no orphan behind. With ``rt_priority`` the children
run under SCHED_FIFO (as a HIL rig's real-time tasks do), where permitted.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from rig.errors import RigError


class LaunchError(Exception):
    """A process of the bench failed to start or to become ready."""


class ChildUsageError(RigError):
    """A bench process refused its arguments or input files (exit code 2) before it was ready.

    The bench passes the user's road, model and parameter files through to its processes, so this is
    the user's bad input, reported with the child's one-line message and exit code 2.
    """


def _die_with_parent() -> None:  # runs in the child between fork and exec
    with contextlib.suppress(Exception):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


OBSERVER_NICE = 10
"""Niceness of the processes that only watch the bus (logger, dashboard): on a machine with few cores the
plant, the ECU and the hub win the CPU when all want it, and the watchers catch up in the idle time
between cycles (their frames wait in their socket buffers meanwhile). Any user may lower a priority."""


def _child_setup(rt_priority: int, nice: int = 0):
    """The pre-exec hook: die with the parent; optionally real-time (SCHED_FIFO) scheduling or a niceness."""

    def setup() -> None:
        _die_with_parent()
        if nice > 0:
            with contextlib.suppress(OSError):
                os.nice(nice)
        if rt_priority > 0:
            with contextlib.suppress(OSError, AttributeError):  # no permission: normal scheduling
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))

    return setup


def rt_priority_allowed(priority: int) -> bool:
    """Whether this process may use SCHED_FIFO at ``priority`` (root, or CAP_SYS_NICE)."""
    try:
        limit = os.sched_get_priority_max(os.SCHED_FIFO)
        return 0 < priority <= limit and os.geteuid() == 0
    except (OSError, AttributeError):
        return False


READY_TIMEOUT_S = 60.0
"""How long a bench process may take to say it is ready."""
_URL_RE = re.compile(r"(ws://\S+)")


@dataclass
class Child:
    """One bench process and the lines it printed."""

    name: str
    proc: subprocess.Popen
    lines: queue.Queue = field(default_factory=queue.Queue)
    stderr_tail: list[str] = field(default_factory=list)

    def wait_ready(self, marker: str, timeout_s: float, should_stop=lambda: False) -> str | None:
        """Block until a stdout line contains ``marker``; returns that line (None if ``should_stop()``)."""
        deadline = time.monotonic() + timeout_s
        while True:
            if should_stop():
                return None
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise LaunchError(f"{self.name} was not ready within {timeout_s:g} s{self._why()}")
            try:
                line = self.lines.get(timeout=min(remaining, 0.1))
            except queue.Empty:
                if self.proc.poll() is not None:
                    error = ChildUsageError if self.proc.returncode == 2 else LaunchError
                    raise error(f"{self.name} exited with code {self.proc.returncode} before it was "
                                f"ready{self._why()}") from None
                continue
            if line is None:
                continue
            if marker in line:
                return line

    def _why(self) -> str:
        time.sleep(0.1)
        tail = [ln for ln in self.stderr_tail if ln.strip()]
        return f": {tail[-1].strip()}" if tail else ""


class Bench:
    """The set of processes of one run; a context manager that always cleans up."""

    def __init__(self, workdir: Path | None = None, grace_s: float = 5.0, rt_priority: int = 0) -> None:
        self.rt_priority = rt_priority
        self.children: list[Child] = []
        self.grace_s = grace_s
        self.workdir = workdir

    def start(self, name: str, args: list[str], realtime: bool = True, nice: int = 0) -> Child:
        """Start ``python ARGS``; ``realtime=False`` keeps a watcher (logger, dashboard) off SCHED_FIFO, ``nice``
        lowers its priority (:data:`OBSERVER_NICE`)."""
        priority = self.rt_priority if realtime else 0
        proc = subprocess.Popen([sys.executable, *args], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, bufsize=1, cwd=self.workdir, env=pythonpath_env(),
                                preexec_fn=_child_setup(priority, nice) if sys.platform.startswith("linux") else None)
        child = Child(name, proc)
        threading.Thread(target=self._pump, args=(proc.stdout, child.lines.put), daemon=True).start()
        threading.Thread(target=self._pump, args=(proc.stderr, self._keep_tail(child)), daemon=True).start()
        self.children.append(child)
        return child

    def start_hub(self, name: str = "hub", host: str = "127.0.0.1", port: int = 0,
                  timeout_s: float = READY_TIMEOUT_S) -> str:
        """Start a CAN hub (``rig bus``'s process) and return the ``ws://`` URL it listens on."""
        hub = self.start(name, ["-m", "rig.bench.hub", "--host", host, "--port", str(port)])
        match = _URL_RE.search(hub.wait_ready("hub listening on", timeout_s) or "")
        if match is None:
            raise LaunchError(f"{name} did not say where it listens")
        return match.group(1)

    @staticmethod
    def _pump(stream, sink) -> None:
        for line in stream:
            sink(line)
        sink(None)

    @staticmethod
    def _keep_tail(child: Child):
        def sink(line: str | None) -> None:
            if line is not None:
                child.stderr_tail.append(line)
                del child.stderr_tail[:-50]
        return sink

    def stop(self, child: Child) -> int:
        """SIGTERM, wait up to the grace period, then SIGKILL; returns the exit code."""
        if child.proc.poll() is None:
            child.proc.send_signal(signal.SIGTERM)
            try:
                child.proc.wait(self.grace_s)
            except subprocess.TimeoutExpired:
                child.proc.kill()
                child.proc.wait()
        return child.proc.returncode

    def stop_all(self) -> dict[str, int]:
        """Stop in reverse start order (plant, ECU, logger, hub), so the logger sees the last frames."""
        return {c.name: self.stop(c) for c in reversed(self.children)}

    def __enter__(self) -> Bench:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()


def pythonpath_env() -> dict[str, str]:
    """Environment for children: the project importable even without an install."""
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONUNBUFFERED"] = "1"
    return env
