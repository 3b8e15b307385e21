"""Ending a process that hosted an FMU: the one exit that PythonFMU 0.7.0's wrapper does not crash.

Light on purpose (only ``os`` and ``sys``): FMPy drives of tests/fmu_drive.py import it without the plant.
"""

from __future__ import annotations

import os
import sys


def end_without_teardown(code: int) -> None:
    """End a process that hosted an FMU without the interpreter's teardown, every output written and flushed.

    The teardown of a process that hosted PythonFMU 0.7.0's wrapper can find a corrupt heap and abort
    ("corrupted double-linked list", SIGABRT) after a complete run: measured on 2026-12-18 in each of seven
    pytest runs of tests/test_fmu_export.py, in 8 of 8 standalone drives with a cold numba cache (as on a
    fresh install), in 0 of 16 with a warm one, always after the last FMI call had returned; on 2026-12-25 a
    fresh-clone test run saw the bench's FMU plant die that way after all its steps (docs/fmi.md). Call it
    only once every result is out: nothing is lost by skipping the teardown then.
    """
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
