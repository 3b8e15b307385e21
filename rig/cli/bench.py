"""The bench commands of ``rig``: run, up, bus, decode, and the thesis scenario matrix.

    rig run --road R --speed V --duration S --controller C --mode lockstep|realtime --log run.log
    rig up --road R --speed V ...     the same in real time, until Ctrl-C
    rig bus [--port P]                a CAN hub on 127.0.0.1 for nodes started by hand
    rig decode run.log [--out F.parquet]
    rig scenarios             the thesis scenario matrix (roads x speeds, Table 2.2 durations)
    rig matrix --out DIR      run it offline with the passive car; Parquet per scenario + summary.csv
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.cli import positive_float
from dbc.contract import default_contract
from dbc.dbc_option import add_dbc_argument
from plant.roads.cli_args import add_road_repeat_argument
from rig.bench.hub import DEFAULT_PORT as DEFAULT_HUB_PORT
from rig.bench.hub import tcp_port
from rig.bench.launcher import OBSERVER_NICE


def _cmd_scenarios(_args: argparse.Namespace) -> int:
    from rig.comfort.matrix import thesis_matrix

    print(f"{'road':10s} {'speed [km/h]':>12s} {'duration [s]':>12s}")
    for e in thesis_matrix():
        print(f"{e.road:10s} {e.speed_kmh:12g} {e.duration_s:12g}")
    return 0


def _cmd_matrix(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rig.comfort.matrix import run_matrix, thesis_matrix, write_summary

    out = Path(args.out)
    entries = thesis_matrix()
    rows = []
    bar = tqdm(total=len(entries), unit="scenario", disable=args.quiet or not sys.stderr.isatty())
    try:
        for e, res in run_matrix(entries, damper_mode=args.damper, drop_first_s=args.drop):
            res.to_parquet(out / f"{e.road}_{e.speed_kmh:g}kmh.parquet")
            rows.append({"road": e.road, "speed_kmh": e.speed_kmh, "duration_s": e.duration_s, **res.summary()})
            bar.update(1)
    finally:
        bar.close()
        if rows:
            write_summary(rows, out / "summary.csv")
    if not args.quiet:
        print(f"{'road':10s} {'km/h':>5s} {'RMS az':>8s} {'min az':>8s} {'max az':>8s}  [m/s^2], "
              f"first {args.drop:g} s dropped, {args.damper} dampers")
        for r in rows:
            print(f"{r['road']:10s} {r['speed_kmh']:5g} {r['az_cog_rms_mps2']:8.3f} {r['az_cog_min_mps2']:8.2f} "
                  f"{r['az_cog_max_mps2']:8.2f}")
        print(f"wrote {len(rows)} Parquet files and {out / 'summary.csv'}")
    return 0


def _cmd_run(args: argparse.Namespace, up: bool = False) -> int:
    from common.stop import StopFlag
    from rig.bench.launcher import rt_priority_allowed
    from rig.bench.run import BenchOptions, run_bench
    from rig.cli.bench_checks import check_before_start, tuned_setting

    check_before_start(args)
    tuned = tuned_setting(args)
    stop = StopFlag().install()
    opt = BenchOptions(road=args.road, speed_kmh=args.speed, duration_s=None if up else args.duration,
                       mode="realtime" if up else args.mode, controller=args.controller, model=args.model,
                       oracle=args.oracle, guard=not args.no_guard, rate_hz=args.rate, log=args.log,
                       record=args.record, seed=args.seed,
                       rt_priority=args.rt_priority, observer_nice=args.observer_nice,
                       road_repeat=args.road_repeat, params=args.params, tuned_params=tuned,
                       vehicle=args.vehicle, port=args.port, dbc=args.dbc,
                       dashboard_port=args.dashboard_port if up and args.dashboard else None,
                       fmu=args.fmu, fmu_map=args.fmu_map, trace_dir=getattr(args, "trace", None))
    if args.rt_priority and not rt_priority_allowed(args.rt_priority):
        print(f"rig: warning: SCHED_FIFO priority {args.rt_priority} is not permitted here; normal scheduling",
              file=sys.stderr)

    def running(urls: dict[str, str]) -> None:
        hub = urls["hub"]
        dash = f"; dashboard {urls['dashboard']}" if "dashboard" in urls else ""
        print(f"bench up: plant stepping in real time; hub {hub} (attach with --interface remote --channel {hub})"
              f"{dash}; Ctrl-C stops", flush=True)

    outcome = run_bench(opt, should_stop=stop, on_running=running if up else None)
    if not args.quiet:
        from rig.bench.run_summary import format_run_summary, ride_figures  # scipy: only once there is a result

        ride = ride_figures(outcome.record, args.rate)
        law = args.controller + (f" (tuned for {args.tuned})" if args.tuned else "")
        lines = format_run_summary(outcome.plant, outcome.ecu, ride, law, opt.mode)
        print("\n".join(lines) if lines else outcome.error)
        bad = {k: v for k, v in outcome.exit_codes.items() if v != 0}
        if bad and not (stop() and outcome.steps == 0):  # a stop during start-up ends children mid-import
            print("exit codes: " + ", ".join(f"{k} {v}" for k, v in outcome.exit_codes.items()))
        for path in (args.log, args.record):
            if path:
                print(f"wrote {path}")
        if opt.trace_dir and outcome.steps > 1:
            from rig.bench.hop_breakdown import TraceError, join_files

            traces = Path(opt.trace_dir)
            try:
                print(join_files(traces / "plant_trace.csv", traces / "ecu_trace.csv").table())
                print(f"wrote {traces / 'plant_trace.csv'}, {traces / 'ecu_trace.csv'}")
            except (TraceError, OSError) as exc:
                print(f"rig: warning: no hop breakdown: {exc}", file=sys.stderr)
    if outcome.steps == 0:
        why = "stopped during start-up" if stop() else "see the error above"
        print(f"rig: error: the plant ran no step ({why}); nothing was simulated", file=sys.stderr)
        return 1
    return 0 if outcome.ok else 1


def _cmd_bus(args: argparse.Namespace) -> int:
    from rig.bench.hub import serve
    return serve(args.host, args.port)


def logger_description() -> str:
    from rig.bench.logger import LOGGER_DESCRIPTION
    return LOGGER_DESCRIPTION + " Prints 'logger ready: FILE' once logging has begun."


def add_logger_cli(parser: argparse.ArgumentParser) -> None:
    from rig.bench.logger import add_logger_arguments
    add_logger_arguments(parser)


def _cmd_log(args: argparse.Namespace) -> int:
    from rig.bench.logger import run_from_args
    return run_from_args(args, "rig log")


def _cmd_decode(args: argparse.Namespace) -> int:
    from dbc.dbc_option import contract_from_args
    from rig.bench.decode import format_frame, read_log, write_parquet

    contract = contract_from_args(args)
    frames = read_log(args.log, contract)
    if args.out:
        n = write_parquet(frames, args.out)
        print(f"decoded {n} frames into {args.out}")
        return 0
    for f in frames:
        print(format_frame(f, contract))
    return 0


def _add_run_args(p: argparse.ArgumentParser, up: bool) -> None:
    from ecu.controllers import DEFAULT_CONTROLLER, controller_names

    p.add_argument("--road", help="road name or .crg file (see 'plant roads list'; required unless --fmu)")
    p.add_argument("--speed", type=float, help="target speed [km/h] (required unless --fmu)")
    p.add_argument("--fmu", metavar="MODEL.fmu", help="an FMI 2.0 co-simulation FMU as the vehicle (plant run --fmu; "
                   "road, speed and vehicle are then the FMU's own); needs --map")
    p.add_argument("--map", dest="fmu_map", metavar="MAP.toml",
                   help="with --fmu: the map of FMU variables to DBC signals (docs/fmi.md)")
    if not up:
        p.add_argument("--duration", type=float, default=30.0, help="simulated time [s] (default 30)")
        p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                       help="lockstep: the plant waits for each command (deterministic; default); realtime: wall "
                            "clock at --rate")
    p.add_argument("--controller", default=DEFAULT_CONTROLLER, choices=controller_names(),
                   help="ECU control law (default %(default)s; 'ecu controllers' lists them)")
    p.add_argument("--model", help="ONNX virtual sensor for the ECU (file or folder; default: the ECU's, "
                   "ecu/models/hybrid-ripple)")
    p.add_argument("--oracle", action="store_true", help="ECU uses the plant's truth unsprung velocities")
    p.add_argument("--no-guard", action="store_true",
                   help="ECU without its out-of-domain guard (ecu run --no-guard), as the thesis ran its network: the "
                        "thesis networks were trained on the passive car, so with the guard they never drive a law")
    p.add_argument("--controller-params", "--params", dest="params", metavar="FILE",
                   help="TOML file with the control law's parameters ([controller] table; --params is the old name)")
    p.add_argument("--tuned", choices=("comfort", "balanced"), metavar="MODE",
                   help="the control law's setting tuned for MODE (comfort or balanced; rig/comfort/tuned/, the "
                        "settings of the README's headline); the headline's proposed system is --controller "
                        "mixed-sh-add --tuned comfort. Not with --controller-params")
    p.add_argument("--vehicle", metavar="FILE", help="vehicle parameter TOML file ('plant params' prints the defaults)")
    p.add_argument("--port", type=tcp_port, default=DEFAULT_HUB_PORT if up else 0,
                   help="the hub's TCP port on 127.0.0.1 (default %(default)s" + (", rig bus's; 0 = any free port)"
                        if up else " = any free port, so runs can go side by side)"))
    p.add_argument("--rate", type=positive_float, default=None,
                   help="cycle rate [Hz] (default: the DBC's cycle rate: "
                        f"{default_contract().cycle_rate_hz:g} for suspension.dbc, 500 for dbc/suspension_fd.dbc; "
                        "with --fmu, the FMU's fixed step if it has one)")
    p.add_argument("--log", help="bus log file; the extension picks the format (.log = candump -l, .asc, .blf, "
                   ".mf4)")
    p.add_argument("--record", help="plant truth of every step (Parquet)")
    if not up:
        p.add_argument("--trace", metavar="DIR",
                       help="lock-step: the plant and the ECU mark each step's way in DIR (plant_trace.csv, "
                       "ecu_trace.csv) and the run ends with where a step's time went, hop by hop "
                       "(docs/can-bus.md#a-lock-step-step-hop-by-hop)")
    add_dbc_argument(p)
    p.add_argument("--seed", type=int, default=None, help="seed of random roads")
    add_road_repeat_argument(p)
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="run the bench processes under SCHED_FIFO priority N (1-99; needs root or CAP_SYS_NICE); "
                        "0 = normal scheduling (default)")
    p.add_argument("--observer-nice", type=int, default=OBSERVER_NICE, metavar="N", choices=range(0, 20),
                   help="niceness of the logger and the dashboard, which only watch the bus (0-19, default "
                        "%(default)s): the plant, ECU and hub get the CPU first on a busy machine")
    if up:
        p.add_argument("--dashboard", action="store_true",
                       help="also serve the live dashboard (rig dashboard) on 127.0.0.1; its URL is printed")
        p.add_argument("--dashboard-port", type=tcp_port, default=8050, metavar="P",
                       help="the dashboard's TCP port (default %(default)s; 0 = any free port)")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")


def add_bench_commands(sub: argparse._SubParsersAction) -> None:
    """``run``, ``up``, ``bus``, ``log`` and ``decode``."""
    run = sub.add_parser("run", help="run a scenario with hub, logger, ECU and plant as separate processes",
                         description="Start a CAN hub on 127.0.0.1 (free port), the logger, the ECU and the plant "
                         "as separate processes, run the scenario, stop everything. Exit code 0 only if every "
                         "process succeeded.")
    _add_run_args(run, up=False)
    run.set_defaults(func=_cmd_run, parser=run)
    up = sub.add_parser("up", help="the same bench in real time, until Ctrl-C",
                        description="Start hub, logger (with --log), ECU and plant in real time, as 'rig run' does, "
                        "and keep them running until Ctrl-C or SIGTERM. Prints one line with the hub's URL (and "
                        "the dashboard's, with --dashboard) once the plant is stepping, and a summary at the end. "
                        "Exit code 0 if every process ended cleanly, 1 if one failed or no step ran.")
    _add_run_args(up, up=True)
    up.set_defaults(func=lambda a: _cmd_run(a, up=True), parser=up)
    bus = sub.add_parser("bus", help="serve a CAN hub (python-can-remote) for nodes started by hand",
                         description="Serve the CAN hub that nodes started by hand join with --interface remote "
                         "(no --channel needed on the default port): plant run, ecu run, rig log, rig dashboard, "
                         "rig inject, 'python -m cantools monitor -i remote -c ws://127.0.0.1:54701/ "
                         "dbc/suspension.dbc'. Ctrl-C stops it.")
    bus.add_argument("--host", default="127.0.0.1", help="listen address (default 127.0.0.1, this machine only)")
    bus.add_argument("--port", type=tcp_port, default=DEFAULT_HUB_PORT,
                     help="TCP port (default %(default)s; 0 = any free port)")
    bus.set_defaults(func=_cmd_bus)
    lg = sub.add_parser("log", help="log the bus to a file (.log candump, .asc, .blf, .mf4, ...) until Ctrl-C",
                        description=logger_description())
    add_logger_cli(lg)
    lg.set_defaults(func=_cmd_log)
    dec = sub.add_parser("decode", help="decode a bus log with the DBC (validity of every frame)",
                         description="Read a bus log (any python-can format by its extension: .log candump, .asc, "
                         ".blf, .mf4, ...), check every frame (CRC, counter, length, ID) and print it decoded, "
                         "value tables and units as cantools prints them; --out writes a long-format Parquet "
                         "table instead (time, frame_id, message, counter, validity, signal, value).")
    dec.add_argument("log", help="log file (.log candump, .asc, .blf, .mf4, ...)")
    add_dbc_argument(dec)
    dec.add_argument("--out", help="write a long-format Parquet table instead of printing")
    dec.set_defaults(func=_cmd_decode)


def add_matrix_commands(sub: argparse._SubParsersAction) -> None:
    """``scenarios`` and ``matrix``: the thesis scenario matrix offline."""
    sub.add_parser("scenarios", help="print the thesis scenario matrix",
                   description="Print the thesis's twelve scenarios (4 roads x 10, 20, 25 km/h) with the durations "
                   "of its Table 2.2; 'rig matrix' runs them.").set_defaults(func=_cmd_scenarios)
    m = sub.add_parser("matrix", help="run the thesis scenario matrix offline and write its tables",
                       description="Run the twelve thesis scenarios in-process (no bus) and write one Parquet "
                       "file per scenario plus summary.csv.")
    m.add_argument("--out", required=True, help="output folder")
    m.add_argument("--damper", choices=("passive", "semi-active"), default="passive",
                   help="damper mode (default passive; semi-active holds the fail-safe current)")
    m.add_argument("--drop", type=float, default=10.0, help="seconds dropped at the start (default and thesis: 10)")
    m.add_argument("--quiet", action="store_true", help="print nothing on success")
    m.set_defaults(func=_cmd_matrix)
