"""The soak benchmark's analysis: what the candump log says, and the figures block with its verdicts.

Kept apart from ``soak.py`` (which starts the processes and samples their memory) so the log
analysis can be reused on any log a real-time run left behind.
"""

from __future__ import annotations

import contextlib
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from dbc.codec import Validity, decode
from dbc.contract import Contract
from rig.bench.decode import read_log
from rig.bench.launcher import rt_priority_allowed

SYNC = "RIG_STEP_SYNC"
COMMAND = "ECU_DAMPER_CMD"
RSS_GROWTH_LIMIT_MB = 10.0
PROCESSES = ("hub", "logger", "ecu", "plant")
_GAPS = Validity.COUNTER_SKIPPED | Validity.COUNTER_REPEATED


@dataclass(frozen=True)
class SoakOptions:
    """What one soak run does: how long, how fast, which scenario and ECU, how often memory is sampled."""

    duration_s: float
    rate_hz: float
    road: str
    speed_kmh: float
    controller: str
    model: str | None
    rt_priority: int
    sample_s: float
    record: bool


# ------------------------------------------------------------------ log
@dataclass
class LogFigures:
    frames: int = 0
    per_id: Counter = field(default_factory=Counter)
    gaps_per_id: Counter = field(default_factory=Counter)
    invalid: int = 0
    invalid_reasons: Counter = field(default_factory=Counter)
    last_sync_step: int | None = None
    last_plant_frame: str | None = None
    last_echo: int | None = None
    """step_echo of the last damper command logged after the last step sync (None if none)."""


def analyse_log(path: Path, contract: Contract) -> LogFigures:
    """Count every frame per ID, check every E2E counter and CRC, find the last step and its answer."""
    plant_ids = {m.frame_id for m in contract.messages_from("PLANT")}
    sync_id = contract.by_name(SYNC).frame_id
    cmd_id = contract.by_name(COMMAND).frame_id
    fig = LogFigures()
    for f in read_log(path, contract):
        d = f.decoded
        fig.frames += 1
        fig.per_id[d.frame_id] += 1
        if d.validity & _GAPS:
            fig.gaps_per_id[d.frame_id] += 1
        if not d.ok:
            fig.invalid += 1
            fig.invalid_reasons.update(d.validity.reasons)
        if d.frame_id in plant_ids:
            fig.last_plant_frame = d.name
            if d.frame_id == sync_id and d.values:
                fig.last_sync_step = int(d.values["step"])
                fig.last_echo = None
        elif d.frame_id == cmd_id and d.values:
            fig.last_echo = int(d.values["step_echo"])
    return fig


def logged_cycles(path: Path, contract: Contract) -> int | None:
    """Steps the plant has completed so far, from the last step sync in the log's tail (for progress)."""
    sync = contract.by_name(SYNC)
    try:
        with path.open("rb") as fh:
            fh.seek(max(0, path.stat().st_size - 8192))
            tail = fh.read().decode("ascii", "replace").splitlines()
    except OSError:
        return None
    for line in reversed(tail):
        parts = line.split()
        if len(parts) == 3 and "#" in parts[2]:
            can_id, _, data = parts[2].partition("#")
            with contextlib.suppress(ValueError):
                if int(can_id, 16) == sync.frame_id:
                    d = decode(sync.frame_id, bytes.fromhex(data), last_counter=None, contract=contract)
                    if d.values:
                        return int(d.values["step"]) + 1
    return None


# ------------------------------------------------------------------ figures
def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def report(opt: SoakOptions, raw: dict, log: LogFigures, contract: Contract, out: Path, keep: bool) -> dict:
    plant, ecu = raw["plant"], raw["ecu"] or {}
    steps = int(plant["steps"])
    planned = round(opt.duration_s * opt.rate_hz)
    expected = planned if not raw["interrupted"] else round(plant["wall_time_s"] * opt.rate_hz)
    plant_specs = sorted(contract.messages_from("PLANT"), key=lambda m: m.frame_id)
    ecu_specs = sorted(contract.messages_from("ECU"), key=lambda m: m.frame_id)
    sent_ok = int(plant["frames_sent"]) == steps * len(plant_specs)
    rows, lost, extra = [], 0, 0
    for spec in sorted(plant_specs + ecu_specs, key=lambda m: m.frame_id):
        want = steps  # the plant sends each of its messages every step; the ECU answers every step sync
        got = log.per_id.get(spec.frame_id, 0)
        lost += max(0, want - got)
        extra += max(0, got - want)
        rows.append((spec, got, want, log.gaps_per_id.get(spec.frame_id, 0)))
    unknown = sum(n for i, n in log.per_id.items() if contract.find(i) is None)
    gaps = sum(log.gaps_per_id.values())
    last_step = steps - 1
    complete = (log.last_sync_step == last_step and log.last_plant_frame == SYNC
                and log.last_echo == last_step % 256)
    rss = raw["rss"].figures(raw["warmup_s"])
    record_note = ""
    if opt.record and "plant" in rss:
        record_note = "  (the plant's growth includes its record, held in memory until written; --no-record " \
                      "excludes it)"

    p = print

    def target(label: str, value: str, ok: bool) -> None:
        p(f"  {label:20s}{value:52s} {_verdict(ok)}")

    title = "soak (interrupted: partial run)" if raw["interrupted"] else "soak"
    sched = (f"SCHED_FIFO priority {opt.rt_priority}" + ("" if rt_priority_allowed(opt.rt_priority)
                                                         else " (not permitted here: normal)")
             if opt.rt_priority else "normal")
    p(f"{title}: real time {opt.rate_hz:g} Hz over the hub, road {opt.road} at {opt.speed_kmh:g} km/h, "
      f"{opt.controller}, model {opt.model or 'shipped'}, scheduling {sched}")
    p(f"  duration            {opt.duration_s:g} s planned, plant loop {plant['wall_time_s']:.1f} s wall, "
      f"run {raw['run_s']:.1f} s")
    p(f"  cycles              {steps} stepped of {expected} expected")
    target("missed cycles", str(int(plant["missed_cycles"])), plant["missed_cycles"] == 0)
    if "wake_late_p99_us" in plant:
        p(f"  wake-up lateness    p50 {plant['wake_late_p50_us']:.0f} us, p99 {plant['wake_late_p99_us']:.0f} us, "
          f"p99.9 {plant['wake_late_p999_us']:.0f} us, max {plant['wake_late_max_us']:.0f} us")
    lat = (f", latency p50 {plant['latency_p50_us'] / 1000:.2f} ms p99 {plant['latency_p99_us'] / 1000:.2f} ms"
           if "latency_p50_us" in plant else "")
    p(f"  commands applied    {int(plant['commands_applied'])} of {steps}, failsafe events "
      f"{int(plant['failsafe_events'])}, plant invalid frames {int(plant['invalid_frames'])}{lat}")
    if ecu:
        p(f"  ecu                 {int(ecu['cycles'])} cycles, {int(ecu['frames_received'])} frames received, "
          f"{int(ecu['invalid_frames'])} invalid, {int(ecu['overruns'])} overruns, cycle max "
          f"{ecu['cycle_time_max_us'] / 1000:.2f} ms")
        if "input_to_command_p99_us" in ecu:  # ecu.cycle_latency
            p(f"  ecu latency         last input frame to encoded command p50 {ecu['input_to_command_p50_us']:.0f} us, "
              f"p99 {ecu['input_to_command_p99_us']:.0f} us, p99.9 {ecu['input_to_command_p999_us']:.0f} us, "
              f"max {ecu['input_to_command_max_us']:.0f} us; {int(ecu.get('warmups', 0))} warm-ups")
    p(f"  frames sent (plant) {int(plant['frames_sent'])} = {steps} steps x {len(plant_specs)} IDs: "
      f"{'yes' if sent_ok else 'NO'}")
    p(f"  frames in log       {log.frames} ({unknown} of unknown ID)")
    p("    ID   message                logged  expected  lost  counter gaps")
    for spec, got, want, g in rows:
        p(f"    {spec.frame_id:03X}  {spec.name:22s} {got:7d}  {want:8d}  {max(0, want - got):4d}  {g:12d}")
    target("frames lost", f"{lost}" + (f" (and {extra} more than expected)" if extra else ""), lost == 0)
    target("counter gaps", str(gaps), gaps == 0)
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(log.invalid_reasons.items()))
    target("invalid frames", f"{log.invalid}" + (f" ({reasons})" if reasons else ""), log.invalid == 0)
    target("log complete", f"last step {log.last_sync_step} of {last_step}, last plant frame "
           f"{'its sync' if log.last_plant_frame == SYNC else log.last_plant_frame}, answer "
           f"{'logged' if log.last_echo == last_step % 256 else 'missing'}", complete)
    p("  RSS [MB]            after warm-up      end              growth    max   peak (VmHWM)")
    rss_ok = {}
    for name, r in rss.items():
        rss_ok[name] = r["growth_mb"] < RSS_GROWTH_LIMIT_MB
        p(f"    {name:8s}  {r['warmup_mb']:8.1f} at {r['warmup_t_s']:4.0f} s  {r['end_mb']:8.1f} at "
          f"{r['end_t_s']:4.0f} s  {r['growth_mb']:+7.2f}  {r['max_mb']:7.1f}  {r['peak_mb']:7.1f}  "
          f"{_verdict(rss_ok[name])}")
    target(f"RSS growth < {RSS_GROWTH_LIMIT_MB:g} MB", ", ".join(f"{n} {_verdict(ok)}" for n, ok in rss_ok.items()),
                 all(rss_ok.values()) and len(rss_ok) == len(PROCESSES))
    if record_note:
        p(record_note)
    figures = {"options": opt.__dict__, "interrupted": raw["interrupted"], "run_s": raw["run_s"], "plant": plant,
               "ecu": ecu, "expected_cycles": expected, "frames_in_log": log.frames,
               "per_id": {f"{s.frame_id:03X}": {"name": s.name, "logged": got, "expected": want, "gaps": g}
                          for s, got, want, g in rows},
               "frames_lost": lost, "frames_extra": extra, "counter_gaps": gaps, "invalid_frames": log.invalid,
               "log_complete": complete, "rss": rss,
               "targets": {"missed_cycles": plant["missed_cycles"] == 0, "frames_lost": lost == 0,
                           "counter_gaps": gaps == 0, "invalid_frames": log.invalid == 0, "log_complete": complete,
                           "rss_growth": all(rss_ok.values())}}
    if keep:
        (out / "soak.json").write_text(json.dumps(figures, indent=1) + "\n")
        raw["rss"].write_csv(out / "rss.csv")
        p(f"  kept in {out}: bus.log" + (", plant.parquet" if opt.record else "") + ", rss.csv, soak.json")
    return figures


