"""Soak: a long real-time run over the default hub; missed cycles, lost frames, memory growth, log completeness.

Hub, logger, ECU and plant run as separate processes (as ``rig run`` starts
them), the plant in real time for ``--duration``. Every ``--sample-s`` the
resident memory (VmRSS) of each process is read from /proc. At the end the
plant's summary line, the ECU's summary line and the candump log (decoded with
the DBC, every E2E counter checked) give the figures, each target with
PASS/FAIL: no missed cycle, no frame lost, no counter gap, no invalid frame,
RSS growth under 10 MB per process from the warm-up sample (at 30 s, or 10 %
of a shorter run) to the end, and a complete log (its last plant frame is the
step sync of the plant's last step, and the ECU's answer to it follows).

A benchmark reports; it does not fail on a target: the exit code is 0 when the
run itself worked, 1 with a one-line error when a process failed, 130 after
Ctrl-C (the processes are stopped in order and the partial run's figures are
printed). A progress line goes to stderr every minute.

    python benchmarks/soak.py [--duration 600] [--rate 100] [--road fatigue] [--speed 20]
                              [--controller skyhook-linear] [--model PATH] [--rt-priority N]
                              [--out DIR] [--sample-s 10] [--no-record]

``--out`` keeps the log (bus.log), the plant record (plant.parquet), the RSS
samples (rss.csv) and the figures (soak.json); without it they go to a
temporary folder that is removed at the end. The plant holds every step of its
record in memory until it writes it, so its RSS grows by design with the
record on; ``--no-record`` measures the plant without it.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from soak_report import PROCESSES, SoakOptions, analyse_log, logged_cycles, report

from common.stop import StopFlag
from common.summary import SUMMARY_FLAG, read_summary
from dbc.contract import load_contract
from rig.bench.decode import LogError
from rig.bench.launcher import OBSERVER_NICE, Bench, Child, LaunchError

READY_TIMEOUT_S = 120.0  # a long road takes a while to build
GRACE_S = 60.0  # the plant writes its record after SIGTERM
WARMUP_S = 30.0
WARMUP_FRACTION = 0.1
PROGRESS_S = 60.0


class SoakError(Exception):
    """A process of the bench failed; one line for the user."""


# ------------------------------------------------------------------ memory
def proc_memory_kb(pid: int) -> tuple[int, int] | None:
    """(VmRSS, VmHWM) of a process in kB, or None once it is gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    try:
        return int(fields["VmRSS"].split()[0]), int(fields["VmHWM"].split()[0])
    except (KeyError, ValueError, IndexError):  # a zombie has no Vm lines
        return None


@dataclass
class RssLog:
    """RSS samples of every process: (seconds since the plant began, {name: kB})."""

    pids: dict[str, int]
    samples: list[tuple[float, dict[str, int]]] = field(default_factory=list)
    peak_kb: dict[str, int] = field(default_factory=dict)

    def sample(self, t: float) -> dict[str, int]:
        row: dict[str, int] = {}
        for name, pid in self.pids.items():
            mem = proc_memory_kb(pid)
            if mem is not None:
                row[name] = mem[0]
                self.peak_kb[name] = max(self.peak_kb.get(name, 0), mem[1])
        if row:
            self.samples.append((t, row))
        return row

    def write_csv(self, path: Path) -> None:
        lines = ["t_s," + ",".join(f"{n}_rss_kb" for n in self.pids)]
        lines += [f"{t:.1f}," + ",".join(str(row.get(n, "")) for n in self.pids) for t, row in self.samples]
        path.write_text("\n".join(lines) + "\n")

    def figures(self, warmup_s: float) -> dict[str, dict[str, float]]:
        """Per process: the first sample at or after warm-up, the last one, growth, max (MB)."""
        out: dict[str, dict[str, float]] = {}
        for name in self.pids:
            series = [(t, row[name]) for t, row in self.samples if name in row]
            if not series:
                continue
            after = [(t, kb) for t, kb in series if t >= warmup_s - 1e-6] or series[-1:]
            (t0, kb0), (t1, kb1) = after[0], series[-1]
            out[name] = {"warmup_t_s": t0, "warmup_mb": kb0 / 1024, "end_t_s": t1, "end_mb": kb1 / 1024,
                         "growth_mb": (kb1 - kb0) / 1024, "max_mb": max(kb for _, kb in series) / 1024,
                         "peak_mb": self.peak_kb.get(name, 0) / 1024}
        return out


# ------------------------------------------------------------------ bench
def _bus(url: str) -> list[str]:
    return ["--interface", "remote", "--channel", url]


@contextlib.contextmanager
def _sigint_blocked():
    """Children started inside inherit a blocked SIGINT, so the terminal's Ctrl-C reaches only this
    script, which then stops the children in order (plant, ECU, logger, hub) and the log stays whole."""
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _start(bench: Bench, name: str, args: list[str], **how: object) -> Child:
    with _sigint_blocked():
        return bench.start(name, args, **how)  # type: ignore[arg-type]


def start_processes(bench: Bench, opt: SoakOptions, out: Path) -> dict[str, Child]:
    """Hub -> logger -> ECU -> plant, each ready before the next, called as ``rig run`` calls them."""
    with _sigint_blocked():
        url = bench.start_hub()
    hub = bench.children[-1]
    logger = _start(bench, "logger", ["-m", "rig.bench.logger", *_bus(url), "--out", str(out / "bus.log")],
                    realtime=False, nice=OBSERVER_NICE)
    logger.wait_ready("logger ready", READY_TIMEOUT_S)
    ecu_args = ["-m", "ecu", "run", "--controller", opt.controller, "--rate", str(opt.rate_hz), *_bus(url),
                SUMMARY_FLAG, str(out / "ecu-summary.json")]
    if opt.model:
        ecu_args += ["--model", opt.model]
    ecu = _start(bench, "ecu", ecu_args)
    ecu.wait_ready("READY", READY_TIMEOUT_S)
    plant_args = ["-m", "plant", "run", "--road", opt.road, "--speed", str(opt.speed_kmh), "--mode", "realtime",
                  "--rate", str(opt.rate_hz), "--duration", str(opt.duration_s), *_bus(url),
                  SUMMARY_FLAG, str(out / "plant-summary.json")]
    if opt.record:
        plant_args += ["--record", str(out / "plant.parquet")]
    plant = _start(bench, "plant", plant_args)
    plant.wait_ready("READY", READY_TIMEOUT_S)
    return {"hub": hub, "logger": logger, "ecu": ecu, "plant": plant}


def last_error(child: Child) -> str:
    tail = [ln.strip() for ln in child.stderr_tail if ln.strip()]
    return tail[-1] if tail else "no message"


def _mb(row: dict[str, int]) -> str:
    return "  ".join(f"{n} {kb / 1024:.1f}" for n, kb in row.items())


def run_soak(opt: SoakOptions, out: Path, stop: StopFlag) -> dict:
    """Run, sample, stop; the raw material of the figures (no analysis of the log yet)."""
    contract = load_contract()
    warmup_s = min(WARMUP_S, WARMUP_FRACTION * opt.duration_s)
    with Bench(grace_s=GRACE_S, rt_priority=opt.rt_priority) as bench:
        children = start_processes(bench, opt, out)
        t0 = time.monotonic()
        rss = RssLog({n: children[n].proc.pid for n in PROCESSES})
        end_sample_t = opt.duration_s - min(1.0, 0.05 * opt.duration_s)  # the last one just before the plant ends
        next_sample, next_progress = warmup_s, PROGRESS_S
        failed: str | None = None
        plant = children["plant"]
        while plant.proc.poll() is None and not stop():
            for name in ("hub", "logger", "ecu"):
                if children[name].proc.poll() is not None:
                    failed = f"{name} exited with code {children[name].proc.returncode} during the run: " \
                             f"{last_error(children[name])}"
            if failed:
                break
            t = time.monotonic() - t0
            if t >= next_sample:
                rss.sample(t)
                next_sample = (end_sample_t if next_sample < end_sample_t <= next_sample + opt.sample_s
                               else next_sample + opt.sample_s)
            if t >= next_progress:
                cycles = logged_cycles(out / "bus.log", contract)
                last = rss.samples[-1][1] if rss.samples else {}
                print(f"soak: {t:5.0f} s  cycles {cycles if cycles is not None else '?'} of "
                      f"{round(opt.duration_s * opt.rate_hz)}  RSS [MB] {_mb(last)}", file=sys.stderr, flush=True)
                next_progress += PROGRESS_S
            with contextlib.suppress(Exception):
                plant.proc.wait(max(0.01, min(0.2, next_sample - t, next_progress - t)))
        if not rss.samples or plant.proc.poll() is None:  # stopped early: the end is now
            rss.sample(time.monotonic() - t0)
        run_s = time.monotonic() - t0
        interrupted = stop() and not failed
        codes = bench.stop_all()
    if failed is None:
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            name = next(n for n in PROCESSES if n in bad)
            failed = f"{name} exited with code {bad[name]}: {last_error(children[name])}"
    return {"codes": codes, "failed": failed, "interrupted": interrupted, "run_s": run_s, "rss": rss,
            "warmup_s": warmup_s, "plant": read_summary(out / "plant-summary.json"),
            "ecu": read_summary(out / "ecu-summary.json")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="real-time run [s] (default 600)")
    ap.add_argument("--rate", type=float, default=100.0, help="cycle rate [Hz] (default 100)")
    ap.add_argument("--road", default="fatigue", help="road (python -m plant roads list; default fatigue)")
    ap.add_argument("--speed", type=float, default=20.0, help="speed [km/h] (default 20)")
    ap.add_argument("--controller", default="skyhook-linear", help="ECU control law (default skyhook-linear)")
    ap.add_argument("--model", default=None, help="ONNX virtual sensor (default: the ECU's shipped model)")
    ap.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority of the bench processes")
    ap.add_argument("--out", default=None, help="keep the log, the plant record, RSS samples and figures here "
                    "(default: a temporary folder, removed)")
    ap.add_argument("--sample-s", type=float, default=10.0, help="RSS sampling period [s] (default 10)")
    ap.add_argument("--no-record", action="store_true", help="the plant keeps and writes no record")
    args = ap.parse_args()
    if args.duration <= 0 or args.rate <= 0 or args.sample_s <= 0:
        ap.error("--duration, --rate and --sample-s must be positive")
    opt = SoakOptions(args.duration, args.rate, args.road, args.speed, args.controller, args.model,
                      args.rt_priority, args.sample_s, not args.no_record)
    stop = StopFlag().install()
    with contextlib.ExitStack() as stack:
        if args.out:
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
        else:
            out = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="soak-")))
        try:
            raw = run_soak(opt, out, stop)
        except LaunchError as exc:
            if stop():
                print("soak: interrupted before the run began", file=sys.stderr)
                return 130
            print(f"soak: error: {exc}", file=sys.stderr)
            return 1
        stop.ignore_further()
        if raw["failed"] and not raw["interrupted"]:
            print(f"soak: error: {raw['failed']}", file=sys.stderr)
            return 1
        if raw["plant"] is None:
            print("soak: error: the plant printed no summary line", file=sys.stderr)
            return 1
        contract = load_contract()
        try:
            log = analyse_log(out / "bus.log", contract)
        except LogError as exc:
            print(f"soak: error: {exc}", file=sys.stderr)
            return 1
        report(opt, raw, log, contract, out, keep=bool(args.out))
    return 130 if raw["interrupted"] else 0


if __name__ == "__main__":
    sys.exit(main())
