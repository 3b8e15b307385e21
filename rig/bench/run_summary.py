"""What ``rig run`` and ``rig up`` print at the end: how the car did and how the bench behaved.

A user who ran a scenario wants the ride first (RMS az and the ISO 2631 weighted a_w of the body's
vertical acceleration, from the plant's full-precision record), then the ECU's side (cycles per state,
cycles per fault flag, the longest cycle), then the bus's (commands applied, frame-to-command
latency, invalid frames, missed cycles, fail-safe events). Counters print as integers; a figure that
the run did not produce (no record, no latency in real time) is left out rather than shown as 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from rig.comfort.metrics import comfort_metrics

_PLANT_COUNTERS = (
    ("steps", "steps"),
    ("commands_applied", "commands applied"),
    ("invalid_frames", "invalid frames"),
    ("missed_cycles", "missed cycles"),
    ("resends", "resends"),
    ("failsafe_events", "fail-safe events"),
)
_RANGE_COUNTERS = (
    ("commands_outside_limits", "commands outside the damper's range"),
    ("saturated_values", "sensor values saturated to their DBC range"),
)
_ECU_COUNTERS = (
    ("cycles", "cycles"),
    ("frames_received", "frames received"),
    ("invalid_frames", "invalid frames"),
    ("spoofed_frames", "spoofed frames"),
    ("unknown_id_frames", "unknown IDs"),
    ("overruns", "overruns"),
)


def ride_figures(record: Mapping[str, Any] | None, rate_hz: float) -> dict[str, float]:
    """RMS az, a_w (Wk) [m/s^2] and the comfort label of the record's ``az_cog``; {} without a record
    (or without ``az_cog``: an FMU plant whose map does not feed it)."""
    if record is None or "az_cog" not in record:
        return {}
    az = np.asarray(record["az_cog"], dtype=float)
    if az.size < 2:
        return {}
    m = comfort_metrics(az, rate_hz)
    return {"az_rms_mps2": m.az_rms, "a_w_mps2": m.a_w, "az_peak_mps2": max(abs(m.az_min), abs(m.az_max)),
            "comfort": m.comfort_label, "duration_s": m.duration_s}


def _share(counts: Mapping[str, int]) -> str:
    total = sum(counts.values()) or 1
    return ", ".join(f"{k} {v} ({100.0 * v / total:.0f} %)" for k, v in sorted(counts.items(), key=lambda kv: -kv[1]))


def _counters(summary: Mapping[str, Any], names: tuple[tuple[str, str], ...]) -> str:
    return ", ".join(f"{label} {int(summary[key])}" for key, label in names if key in summary)


def format_run_summary(plant: Mapping[str, Any] | None, ecu: Mapping[str, Any] | None,
                       ride: Mapping[str, Any], controller: str, mode: str = "lockstep") -> list[str]:
    """The lines printed after a bench run (each one a short sentence for people)."""
    lines = []
    if ride:
        lines.append(f"ride: RMS az {ride['az_rms_mps2']:.3f} m/s^2, a_w {ride['a_w_mps2']:.3f} m/s^2 "
                     f"({ride['comfort']}), peak |az| {ride['az_peak_mps2']:.2f} m/s^2 over "
                     f"{ride['duration_s']:.1f} s, controller {controller}")
    elif plant is not None and "az_cog_rms_mps2" in plant:  # an endless run keeps no record: the running RMS
        lines.append(f"ride: RMS az {float(plant['az_cog_rms_mps2']):.3f} m/s^2 over {int(plant['steps'])} steps, "
                     f"controller {controller} (a_w and the peak need the record: --record FILE)")
    if ecu is not None:
        states = ecu.get("state_cycles") or {}
        if states:
            lines.append("ECU states: " + _share(states))
        faults = ecu.get("fault_cycles") or {}
        lines.append("ECU faults: " + (", ".join(f"{k} {v} cycles" for k, v in sorted(faults.items()))
                                       if faults else "none"))
        text = _counters(ecu, _ECU_COUNTERS)
        if int(ecu.get("law_speed_held_cycles", 0)):  # ecu.law_domain: a speed the law's setting was not tuned at
            text += (f", {int(ecu['law_speed_held_cycles'])} cycles held at the damper's own setting (speed outside "
                     "the law's speed domain)")
        if "cycle_time_max_us" in ecu:
            text += f", longest cycle {float(ecu['cycle_time_max_us']):.0f} us"
        if "input_to_command_p99_us" in ecu:  # ecu.cycle_latency: the ECU's own share of the plant's wait
            text += (f"; last input frame to encoded command p50 {float(ecu['input_to_command_p50_us']):.0f} us, "
                     f"p99 {float(ecu['input_to_command_p99_us']):.0f} us")
        lines.append("ECU: " + text)
    if plant is not None:
        text = _counters(plant, _PLANT_COUNTERS)
        if "wake_late_p99_us" in plant:  # real time (plant.pacer)
            text += (f", woke late by p99 {float(plant['wake_late_p99_us']):.0f} us, "
                     f"max {float(plant['wake_late_max_us']):.0f} us")
        lines.append("plant: " + text)
        bus = [_counters(plant, _RANGE_COUNTERS)]
        if "latency_p50_us" in plant:
            bus.insert(0, f"frame-to-command latency p50 {float(plant['latency_p50_us']) / 1000:.2f} ms, "
                          f"p99 {float(plant['latency_p99_us']) / 1000:.2f} ms")
        if "wall_time_s" in plant and float(plant["wall_time_s"]) > 0 and ride and mode == "lockstep":
            bus.append(f"{ride['duration_s'] / float(plant['wall_time_s']):.1f}x real time")
        lines.append("bus: " + "; ".join(b for b in bus if b))
    return lines
