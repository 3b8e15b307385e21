"""``plant run``: the plant as a CAN node, in lock-step or real time.

    plant run --road cleats --speed 20 --duration 30 --mode lockstep \\
              --interface remote --channel ws://127.0.0.1:54701/ --record plant.parquet

The driving options (``--steer``, ``--speed-profile``, ``--payload-kg``, ...) are those of
``plant simulate`` (:mod:`plant.cli_driving`); without them the car drives straight with the
wheel held at zero at constant speed, like the rig's in-process runs.

Without ``--duration`` a real-time run is endless: the car drives the road's
profile lap after lap (a 60 s lap; the seam between laps is a small step on
non-periodic roads). Prints ``READY`` (one line) once it is on the bus, ``STEPPING`` once the first
step's frames are sent, a summary line at the end,
and writes the record (the full-precision truth of every step) on exit, also
after SIGINT or SIGTERM, which stop the run cleanly with exit code 0.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from common.cli import milliseconds
from common.sched_slice import request_short_slice
from common.stop import StopFlag
from common.summary import add_summary_argument, summary_line, write_summary
from dbc.bus.config import add_bus_arguments, bus_config_from_args, open_bus
from dbc.contract import default_contract
from dbc.dbc_option import add_dbc_argument, contract_from_args
from plant.answer_spin import DEFAULT_ANSWER_SPIN_S, AnswerSpin, AnswerSpinConfig
from plant.can_frames import check_plant_contract
from plant.can_node import PlantNode
from plant.cli_driving import (
    STEERING_OPTIONS,
    add_driving_arguments,
    speed_profile_from_args,
    steering_from_args,
    vehicle_from_args,
)
from plant.errors import PlantError
from plant.roads.cli_args import add_road_repeat_argument
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario, SimConfig
from plant.simulator import Simulator
from plant.step_trace import StepTrace

ENDLESS_LAP_S = 60.0
"""An endless (real-time, no --duration) run drives a road this long at its speed, lap after lap."""


def add_run_parser(sub: argparse._SubParsersAction, road_help: str, positive_float, speed) -> None:
    run = sub.add_parser("run", help="run the plant as a CAN node (lock-step or real time)",
                         description="Simulate the vehicle and exchange CAN frames with an ECU: sensor, truth and "
                         "step-sync frames out, damper commands in. The dampers are semi-active; until the first "
                         "valid command, and after 3 cycles without one (real time; invalid commands do not count), "
                         "they hold the fail-safe current, recorded per step. On the hub a lost bus is reported and "
                         "rejoined.")
    run.add_argument("--road", help=road_help + " (required unless --fmu)")
    run.add_argument("--speed", type=speed, help="target speed [km/h] (required unless --fmu)")
    run.add_argument("--fmu", metavar="MODEL.fmu",
                     help="run this FMI 2.0 co-simulation FMU as the vehicle instead of the built-in plant "
                          "(FMPy drives it; needs --map); 'plant fmu' exports the built-in plant as one")
    run.add_argument("--map", dest="fmu_map", metavar="MAP.toml",
                     help="with --fmu: the TOML file that ties FMU variables to DBC signals and the damper "
                          "commands to FMU inputs (plant/fmu/channel_map.py; 'plant fmu' writes one)")
    run.add_argument("--fmu-param", action="append", default=[], metavar="NAME=VALUE",
                     help="with --fmu: set an FMU parameter before initialisation (repeatable; overrides the "
                          "map's [parameters])")
    run.add_argument("--duration", type=positive_float, default=None,
                     help="simulated time [s] (default: 30 in lock-step; until SIGINT/SIGTERM in real time)")
    run.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                     help="lockstep: wait for the ECU's answer every step (deterministic; the default); "
                          "realtime: wall clock")
    run.add_argument("--rate", type=positive_float, default=None,
                     help="cycle rate [Hz] (default: the DBC's cycle rate, "
                          f"{default_contract().cycle_rate_hz:g} for suspension.dbc; with --fmu, the rate of the "
                          "FMU's fixed communication step if it has one)")
    run.add_argument("--record", help="write the truth of every step to this Parquet file at the end")
    run.add_argument("--trace", metavar="FILE.csv",
                     help="lock-step: write each step's wall-clock marks (step start, physics done, frames encoded, "
                          "the hub's stamp on the answer, answer read) to this CSV at the end; joined with 'ecu run "
                          "--trace' (rig run --trace, benchmarks/step_breakdown.py) they say where a step's time goes")
    run.add_argument("--vehicle", "--params", dest="params", metavar="FILE",
                     help="vehicle parameter TOML file (see 'plant params'; --params is the old name)")
    run.add_argument("--answer-timeout", type=positive_float, default=5.0,
                     help="lock-step: seconds to wait for the ECU's command before failing (default 5)")
    run.add_argument("--answer-poll-ms", type=milliseconds, default=DEFAULT_ANSWER_SPIN_S * 1000,
                     help="lock-step: poll for the ECU's command this long before sleeping [ms] (default "
                          f"{DEFAULT_ANSWER_SPIN_S * 1000:g}), in the blocks of steps where the plant measures that "
                          "polling is faster (a quiet machine), else sleep at once; 0 = always sleep")
    run.add_argument("--seed", type=int, default=None, help="seed of random roads")
    add_road_repeat_argument(run)
    add_driving_arguments(run)
    add_summary_argument(run)
    add_dbc_argument(run)
    add_bus_arguments(run)
    run.set_defaults(func=cmd_run, parser=run)


def _native_plant(args: argparse.Namespace, duration: float | None) -> Simulator:
    missing = [flag for flag, value in (("--road", args.road), ("--speed", args.speed)) if value is None]
    if missing:
        args.parser.error(f"the following arguments are required: {', '.join(missing)} (or --fmu MODEL.fmu)")
    if args.fmu_map or args.fmu_param:
        args.parser.error(f"{'--map' if args.fmu_map else '--fmu-param'} belongs to --fmu, which is not given")
    vehicle = vehicle_from_args(args)
    endless = duration is None
    length_s = ENDLESS_LAP_S if endless else duration
    scenario = Scenario(speed_kmh=args.speed, duration_s=length_s, damper_mode="semi-active",
                        steering=steering_from_args(args), speed_profile=speed_profile_from_args(args, args.speed))
    road = make_road(args.road, length_m=road_length_for(scenario.max_speed_kmh, length_s, vehicle.wheelbase_m),
                     seed=args.seed, repeat=args.road_repeat, lazy=not endless)  # only the road around the car
    return Simulator(road, scenario, vehicle=vehicle, config=SimConfig(output_rate_hz=args.rate), endless=endless)


def _vehicle_flags_given(args: argparse.Namespace) -> list[str]:
    """The options that describe the built-in plant's car and road, which an FMU brings itself."""
    given = [flag for dest, flag in (("road", "--road"), ("speed", "--speed"), ("params", "--vehicle"),
                                     ("seed", "--seed"), *STEERING_OPTIONS, ("speed_profile", "--speed-profile"))
             if getattr(args, dest, None) is not None]
    if args.payload_kg:
        given.append("--payload-kg")
    if args.tyre_stiffness_factor != 1.0:
        given.append("--tyre-stiffness-factor")
    if args.road_repeat != "auto":
        given.append("--road-repeat")
    return given


def _fmu_plant(args: argparse.Namespace, contract):
    from plant.fmu.channel_map import load_map, with_parameters
    from plant.fmu.fmu_plant import FmuPlant

    if not args.fmu_map:
        args.parser.error("--fmu needs --map MAP.toml (which FMU variable is which DBC signal; 'plant fmu' writes "
                          "one for the built-in plant)")
    given = _vehicle_flags_given(args)
    if given:
        args.parser.error(f"{', '.join(given)}: with --fmu the FMU is the car; set its parameters in the map's "
                          "[parameters] or with --fmu-param NAME=VALUE")
    if args.rate is None:
        from plant.fmu.fmu_description import fixed_step_s, read_description

        step = fixed_step_s(read_description(Path(args.fmu)))
        args.rate = 1.0 / step if step else contract.cycle_rate_hz
    return FmuPlant(args.fmu, with_parameters(load_map(args.fmu_map), args.fmu_param), contract, args.rate)


def cmd_run(args: argparse.Namespace) -> int:
    if args.trace and args.mode != "lockstep":
        raise PlantError("--trace marks lock-step steps only: give --mode lockstep, or drop --trace")
    stop = StopFlag().install()  # first: a stop during start-up is graceful too
    request_short_slice()  # wake-ups preempt a busy core sooner (common.sched_slice)
    duration = args.duration if args.duration is not None else (30.0 if args.mode == "lockstep" else None)
    contract = contract_from_args(args)
    check_plant_contract(contract)
    if args.fmu:
        sim = _fmu_plant(args, contract)
    else:
        args.rate = args.rate or contract.cycle_rate_hz
        sim = _native_plant(args, duration)
    try:
        rc = _run_node(args, sim, contract, duration, stop)
    finally:
        if args.fmu:
            sim.close()
    if args.fmu:  # its record, summary and log lines are out; the FMU wrapper's teardown can abort
        from plant.fmu.teardown import end_without_teardown

        end_without_teardown(rc)
    return rc


def _run_node(args: argparse.Namespace, sim, contract, duration: float | None, stop: StopFlag) -> int:
    bus_cfg = bus_config_from_args(args)
    bus = open_bus(bus_cfg, reconnect=bus_cfg.interface == "remote")  # the hub may restart mid-run
    spin = AnswerSpin(AnswerSpinConfig(spin_s=args.answer_poll_ms / 1000)) if args.mode == "lockstep" else None
    node = PlantNode(sim, bus, contract, answer_timeout_s=args.answer_timeout, keep_rows=bool(args.record),
                     answer_spin=spin)
    node.on_first_step = lambda: print("STEPPING", flush=True)  # for launchers: the run has really begun
    if args.trace:
        node.trace = StepTrace()
    try:
        print("READY", flush=True)
        n = None if duration is None else round(duration * args.rate)
        if args.mode == "lockstep":
            node.run_lockstep(n, should_stop=stop)
        else:
            node.run_realtime(n, should_stop=stop)
    finally:
        stop.ignore_further()
        bus.shutdown()
        if args.record:
            node.record().to_parquet(args.record)
        if node.trace is not None:
            node.trace.write_csv(args.trace)
        summary = node.node_summary()
        write_summary(args.summary_json, summary)
        print(summary_line("plant", summary), file=sys.stderr, flush=True)
    return 0
