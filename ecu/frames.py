"""Frames from state on the ECU side (pure): the values of its three messages for one cycle."""

from __future__ import annotations

import numpy as np

from ecu.core import CycleOutput

CORNERS = ("fl", "fr", "rl", "rr")
ESTIMATE_LIMIT_MPS = 4.0  # the DBC's est_zu_dot_* range (12 bit, 2 mm/s)


def command_values(out: CycleOutput, step: int) -> dict[str, float]:
    """ECU_DAMPER_CMD: mode, four currents, the step it answers (mod 256)."""
    cmd = {"mode": float(int(out.mode)), "step_echo": float(step % 256)}
    for c, i in zip(CORNERS, out.currents_a, strict=True):
        cmd[f"current_{c}"] = float(i)
    return cmd


def estimate_values(out: CycleOutput) -> dict[str, float]:
    """ECU_VS_ESTIMATES: the virtual sensor's four velocities and their validity."""
    est = {}
    for c, v, ok in zip(CORNERS, out.estimates_mps, out.estimates_valid, strict=True):
        est[f"vs_valid_{c}"] = float(bool(ok))
        est[f"est_zu_dot_{c}"] = float(np.clip(v, -ESTIMATE_LIMIT_MPS, ESTIMATE_LIMIT_MPS)) if ok else 0.0
    return est


def status_values(out: CycleOutput, cycle_time_s: float, rx_invalid: int, overruns: int) -> dict[str, float]:
    """ECU_STATUS: state, fault flags, the cycle's compute time [us] and saturating counters."""
    return {
        "state": float(int(out.state)), "fault_flags": float(int(out.faults) & 0xFFFF),
        "cycle_time_max": float(min(round(cycle_time_s * 1e6), 65535)),
        "rx_invalid": float(min(rx_invalid, 255)), "overruns": float(min(overruns, 255)),
    }
