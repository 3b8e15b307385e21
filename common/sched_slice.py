"""A short scheduler slice for the bench's time-critical processes (Linux 6.12+, no rights needed).

Why: on a machine with few cores, a bench process that wakes up (a frame arrived, a deadline came)
waits until the task running on its core has used its slice, about 1-3 ms under Linux's EEVDF
scheduler, and longer when several tasks queue: a browser rendering the dashboard was enough to make
the real-time plant miss 10 ms cycles. Since Linux 6.12 a normal (SCHED_OTHER) task may ask for a
shorter slice with ``sched_setattr``'s ``sched_runtime``; EEVDF then gives it an earlier virtual
deadline, so it preempts a long-slice task when it wakes. It does not raise the task's share of the
CPU (its nice value is unchanged) and needs no capability, unlike SCHED_FIFO or a negative nice.
The setting is per thread and inherited by threads created afterwards: call it before starting any.

On older kernels the call succeeds without effect (the field is ignored for SCHED_OTHER) or fails
with EINVAL; on other systems it is skipped. Either way the bench runs as before.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import platform
import sys

__all__ = ["SHORT_SLICE_US", "current_slice_us", "request_short_slice"]

SHORT_SLICE_US = 100
"""The slice asked for [us]: the kernel's minimum (0.1 ms)."""
_SYSCALLS = {"x86_64": (314, 315), "aarch64": (274, 275)}  # sched_setattr, sched_getattr


class _SchedAttr(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("sched_policy", ctypes.c_uint32), ("sched_flags", ctypes.c_uint64),
                ("sched_nice", ctypes.c_int32), ("sched_priority", ctypes.c_uint32),
                ("sched_runtime", ctypes.c_uint64), ("sched_deadline", ctypes.c_uint64),
                ("sched_period", ctypes.c_uint64), ("sched_util_min", ctypes.c_uint32),
                ("sched_util_max", ctypes.c_uint32)]


def _calls() -> tuple[ctypes.CDLL, int, int] | None:
    numbers = _SYSCALLS.get(platform.machine())
    if not sys.platform.startswith("linux") or numbers is None:
        return None
    try:
        return ctypes.CDLL(None, use_errno=True), *numbers
    except OSError:
        return None


def _get(tid: int = 0) -> _SchedAttr | None:
    calls = _calls()
    if calls is None:
        return None
    libc, _set, get = calls
    attr = _SchedAttr()
    attr.size = ctypes.sizeof(_SchedAttr)
    if libc.syscall(get, tid, ctypes.byref(attr), ctypes.sizeof(_SchedAttr), 0) != 0:
        return None
    return attr


def current_slice_us(tid: int = 0) -> float | None:
    """The requested slice [us] of thread ``tid`` (0: this one; the kernel's default if none was asked),
    None where unknown."""
    attr = _get(tid)
    return None if attr is None else attr.sched_runtime / 1000.0


def request_short_slice(slice_us: int = SHORT_SLICE_US) -> bool:
    """Ask for a ``slice_us`` slice for this thread (and threads it starts later); True if the kernel took it.

    Only a SCHED_OTHER thread is changed: a SCHED_FIFO one (``--rt-priority``) keeps its policy.
    ``RIG_DEFAULT_SLICE=1`` in the environment skips it, to compare against the kernel's default.
    """
    if os.environ.get("RIG_DEFAULT_SLICE") == "1":
        return False
    attr, calls = _get(), _calls()
    if attr is None or calls is None or attr.sched_policy != 0:  # 0 = SCHED_OTHER
        return False
    libc, set_call, _get_call = calls
    attr.sched_runtime = int(slice_us) * 1000
    with contextlib.suppress(OSError):
        if libc.syscall(set_call, 0, ctypes.byref(attr), 0) == 0:
            return current_slice_us() == float(slice_us)
    return False
