"""One fault-campaign row from what a run left behind: the plant-side bus log and the plant's record.

What the ECU noticed is read from its ECU_STATUS frames on the plant's bus (state and fault flags,
every cycle); what the plant noticed is the per-step fail-safe flag of its record (the truth). Both
are put on the simulated time axis: a status frame belongs to the step of the latest RIG_STEP_SYNC
before it.

- detected: the ECU left ACTIVE or raised a fault flag (OVERRUN aside: the ECU's own cycle took longer
  than its period, which wall-clock load brings about in any run, fault-free ones included; it stays in
  the flags column), or the plant put its dampers on the
  fail-safe current itself (no usable command for 3 cycles; a fail-safe the ECU asked for is the
  ECU's detection), at or after the fault's start (and before its end plus ``LATE_S``).
- time to detect: from the fault's start to the first such sign.
- time to recover: from the fault's end to the moment after which every status is ACTIVE without
  flags and the plant's dampers are off the fail-safe until the end of the run (0 if that holds
  from the fault's end on, NaN if never).
- comfort change: RMS of the body's vertical acceleration from the fault's start to the end,
  against the same window of the fault-free run.
- commands outside limits: damper commands on the bus that the plant applies as currents (not a
  fail-safe mode) with a current outside 0.3-1.6 A, plus the commands the plant applied outside
  its damper's range (counted before the damper clips them), plus record steps whose damper
  current left that range. Must be zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.stats import rms
from dbc.codec import Validity
from dbc.vocabulary import CORNERS
from ecu.status_flags import EcuState, Fault
from plant.can_frames import FAILSAFE_MODES
from plant.damper import DamperMap
from plant.sim_result import SimResult
from rig.bench.decode import read_log

#: The physical damper's working range: a command outside it is a limit violation.
CURRENT_MIN_A, CURRENT_MAX_A = DamperMap().current_min_a, DamperMap().current_max_a
LATE_S = 1.5
"""A sign of the fault this long after its end still counts as detecting it (e.g. a 1 s stuck check)."""
_UNTRUSTED = Validity.BAD_CRC | Validity.BAD_LENGTH | Validity.UNKNOWN_ID


@dataclass(frozen=True)
class StatusTrace:
    """The ECU's status per step (simulated time), and the bus's damper commands outside the limits."""

    time_s: np.ndarray
    state: np.ndarray
    flags: np.ndarray
    commands_outside: int


def status_trace(log: str | Path) -> StatusTrace:
    """ECU_STATUS frames of a plant-side log, on the simulated time of the latest step-sync."""
    t_sim = 0.0
    times, states, flags = [], [], []
    outside = 0
    for frame in read_log(log):
        d = frame.decoded
        if d.validity & _UNTRUSTED or d.name is None:
            continue
        if d.name == "RIG_STEP_SYNC":
            t_sim = d.values["sim_time"]
        elif d.name == "ECU_STATUS":
            times.append(t_sim)
            states.append(int(d.values["state"]))
            flags.append(int(d.values["fault_flags"]))
        elif d.name == "ECU_DAMPER_CMD" and int(d.values["mode"]) not in FAILSAFE_MODES:  # the plant applies it
            cur = [d.values[f"current_{c}"] for c in CORNERS]
            outside += any(not CURRENT_MIN_A - 1e-9 <= c <= CURRENT_MAX_A + 1e-9 for c in cur)
    return StatusTrace(np.array(times), np.array(states, dtype=int), np.array(flags, dtype=int), outside)




#: Flags that are no sign of an injected fault (the ECU's compute time against its period).
TIMING_FLAGS = Fault.OVERRUN


def fault_signs(states: np.ndarray, flags: np.ndarray) -> np.ndarray:
    """Per status frame: is it a sign of a fault (not ACTIVE, or a flag other than :data:`TIMING_FLAGS`)?"""
    return (np.asarray(states) != EcuState.ACTIVE) | ((np.asarray(flags, dtype=int) & ~int(TIMING_FLAGS)) != 0)


def flag_names(bits: int) -> str:
    return "+".join(f.name for f in Fault if f.name and bits & f) or "-"


def analyse(log: str | Path, record: SimResult, start_s: float, stop_s: float,
            reference: SimResult | None) -> dict[str, object]:
    """The campaign row of one run whose fault was active from ``start_s`` to ``stop_s`` (simulated)."""
    trace = status_trace(log)
    t_rec = np.asarray(record["time"])
    failsafe = np.asarray(record["damper_failsafe"]) > 0.5
    own_failsafe = np.asarray(record["failsafe_timeout"]) > 0.5  # the plant's decision, not the ECU's request
    bad_status = fault_signs(trace.state, trace.flags)
    in_fault = (trace.time_s >= start_s) & (trace.time_s <= stop_s + LATE_S)
    # the plant leaves its start-up fail-safe at the first command: only a later entry is a detection
    first_cmd = int(np.argmax(~failsafe)) if np.any(~failsafe) else len(failsafe)
    later = np.arange(len(t_rec)) > first_cmd
    plant_signs = t_rec[(t_rec >= start_s) & (t_rec <= stop_s + LATE_S) & own_failsafe & later]
    ecu_signs = trace.time_s[in_fault & bad_status]
    candidates = [s[0] for s in (ecu_signs, plant_signs) if s.size]
    detected = bool(candidates)
    t_detect = (min(candidates) - start_s) if detected else math.nan
    by = "+".join(n for n, s in (("ecu", ecu_signs), ("plant", plant_signs)) if s.size) or "-"
    t_recover = math.nan
    if detected:
        after = trace.time_s >= stop_s
        bad_after_ecu = trace.time_s[after & bad_status]
        bad_after_plant = t_rec[(t_rec >= stop_s) & failsafe & later]
        bad = [float(s[-1]) for s in (bad_after_ecu, bad_after_plant) if s.size]
        end = min(float(t_rec[-1]), float(trace.time_s[-1]) if trace.time_s.size else float(t_rec[-1]))
        if not bad:
            t_recover = 0.0  # clean from the fault's end on
        elif max(bad) < end - 0.05:
            t_recover = max(bad) + 1.0 / record.sample_rate_hz - stop_s  # the first clean step after the last bad one
    severity = np.where(trace.state[in_fault] == EcuState.INIT, EcuState.FAILSAFE, trace.state[in_fault])
    worst = int(severity.max()) if severity.size else int(EcuState.ACTIVE)  # ACTIVE < DEGRADED < FAILSAFE
    cur = np.stack([np.asarray(record[f"damper_current_{c}"]) for c in CORNERS])
    record_outside = int(np.sum(np.any((cur < CURRENT_MIN_A - 1e-6) | (cur > CURRENT_MAX_A + 1e-6), axis=0)))
    record_outside += int(record.metadata.get("node", {}).get("commands_outside_limits", 0))  # before the clip
    az_rms = rms(np.asarray(record.window(start_s)["az_cog"]))
    ref_rms = rms(np.asarray(reference.window(start_s)["az_cog"])) if reference is not None else math.nan
    return {
        "detected": detected, "detected_by": by, "time_to_detect_s": round(t_detect, 3),
        "time_to_recover_s": round(t_recover, 3), "worst_state": EcuState(worst).name,
        "fault_flags": flag_names(int(np.bitwise_or.reduce(trace.flags[in_fault])) if np.any(in_fault) else 0),
        "plant_failsafe_steps": int(np.sum(failsafe[first_cmd:])),
        "az_rms_mps2": round(az_rms, 4),
        "comfort_change_pct": round(100.0 * (az_rms / ref_rms - 1.0), 2) if ref_rms == ref_rms else math.nan,
        "commands_outside_limits": trace.commands_outside + record_outside,
    }
