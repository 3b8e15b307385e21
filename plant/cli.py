"""The ``plant`` command: simulate the vehicle on a road, export and plot roads.

    plant simulate --road cleats --speed 20 --duration 30 --out run.parquet
    plant simulate --scenario run.toml --out run.parquet     (road, speed, duration, seed, steering from a file)
    plant simulate --road iso8608-C --speed 40 --steer lane-change --payload-kg 300 --out lc.parquet
    plant roads export parallel --out parallel.crg
    plant roads plot fatigue --out fatigue.png
    plant params > vehicle.toml
    plant fmu --out suspension_plant.fmu --road cleats --speed 20     (the plant as an FMI 2.0 FMU)
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import fields

import numpy as np

from common.cli import OneLineArgumentParser, non_negative, positive_float, run_cli, whole_number
from dbc.bus.config import BusConfigError
from dbc.contract import default_contract
from dbc.errors import DbcError
from dbc.vocabulary import CORNERS
from plant.can_node import NodeFailure
from plant.cli_driving import (
    STEERING_OPTIONS,
    add_driving_arguments,
    speed_profile_from_args,
    steering_from_args,
    vehicle_from_args,
)
from plant.cli_roads import ROAD_HELP, add_roads_parser
from plant.cli_run import add_run_parser
from plant.current_series import CurrentSeriesError, read_currents
from plant.errors import PlantError
from plant.fmu.cli import add_fmu_parser
from plant.roads.cli_args import add_road_repeat_argument
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario, SimConfig
from plant.scenario_file import ScenarioFile, load_scenario_file
from plant.sim_result import SimResult
from plant.simulator import Simulator
from plant.vehicle_params import VehicleParams

_ROAD_HELP = ROAD_HELP


_seed = whole_number(0)


_speed = non_negative("km/h", "speed must be >= 0 km/h")


_SCENARIO_OPTIONS = (("road", "--road"), ("speed", "--speed"), ("duration", "--duration"), ("seed", "--seed"),
                     *STEERING_OPTIONS)


def _run_spec(args: argparse.Namespace) -> ScenarioFile:
    """Road, speed, duration, seed and steering: from --scenario FILE, or from the options (never both)."""
    given = [flag for dest, flag in _SCENARIO_OPTIONS if getattr(args, dest) is not None]
    if args.scenario:
        if given:
            args.parser.error(f"--scenario sets road, speed, duration, seed and steering; drop {', '.join(given)}")
        return load_scenario_file(args.scenario)
    missing = [flag for dest, flag in (("road", "--road"), ("speed", "--speed")) if getattr(args, dest) is None]
    if missing:
        args.parser.error(f"the following arguments are required: {', '.join(missing)} (or --scenario FILE)")
    return ScenarioFile(path=None, road=args.road, speed_kmh=args.speed,
                        duration_s=30.0 if args.duration is None else args.duration, seed=args.seed,
                        steering=steering_from_args(args))


def _replayed(args: argparse.Namespace, spec: ScenarioFile) -> tuple[ScenarioFile, np.ndarray]:
    """--currents: the series, and the run's length (the file's, unless --duration is shorter)."""
    if args.damper == "passive":
        args.parser.error("--currents drives the semi-active dampers: drop --damper passive")
    if args.current is not None:
        args.parser.error("--currents gives the current of every step: drop --current")
    currents = read_currents(args.currents, args.rate)
    n_file = currents.shape[0]
    if args.duration is None and not args.scenario:
        return dataclasses.replace(spec, duration_s=n_file / args.rate), currents
    n = round(spec.duration_s * args.rate)
    if n > n_file:
        raise CurrentSeriesError(f"{args.currents}: {n_file} rows, {spec.duration_s:g} s needs {n}")
    return spec, currents[:n]


def _cmd_simulate(args: argparse.Namespace) -> int:
    spec = _run_spec(args)
    currents = None
    if args.currents:
        spec, currents = _replayed(args, spec)
    damper = args.damper or ("semi-active" if currents is not None else "passive")
    vehicle = vehicle_from_args(args)
    scenario = Scenario(speed_kmh=spec.speed_kmh, duration_s=spec.duration_s, steering=spec.steering,
                        damper_mode=damper, initial_current_a=args.current,
                        speed_profile=speed_profile_from_args(args, spec.speed_kmh))
    config = SimConfig(output_rate_hz=args.rate)
    road = make_road(spec.road, length_m=road_length_for(scenario.max_speed_kmh, spec.duration_s, vehicle.wheelbase_m),
                     seed=spec.seed, repeat=args.road_repeat)
    sim = Simulator(road, scenario, vehicle=vehicle, config=config)
    if currents is None:
        result = sim.run(progress=not args.quiet and sys.stderr.isatty())
    else:  # step by step, as the plant node does: each step with its own currents
        result = SimResult.from_rows(np.array([sim.step(c) for c in currents]), config.dt_output_s, sim.describe())
    result.to_parquet(args.out)
    if args.plot:
        from plant.sim_plot import plot_run
        plot_run(result, args.plot)
    if not args.quiet:
        _print_summary(result.summary(), road.name, spec, damper)
        print(f"wrote {args.out} ({len(result)} rows x {len(result.names)} columns)"
              + (f" and {args.plot}" if args.plot else ""))
    return 0


def _print_summary(summary: dict[str, float], road_name: str, spec: ScenarioFile, damper: str) -> None:
    print(f"{road_name} at {spec.speed_kmh:g} km/h for {spec.duration_s:g} s, {damper} dampers")
    print(f"  az_cog   RMS {summary['az_cog_rms_mps2']:.3f} m/s^2   min {summary['az_cog_min_mps2']:.2f}   "
          f"max {summary['az_cog_max_mps2']:.2f}")
    print(f"  speed    mean {summary['mean_speed_kmh']:.2f} km/h")
    print("  corner   mean load [N]   load variation   peak travel [mm]   airborne")
    for c in CORNERS:
        print(f"  {c.upper():6s}   {summary[f'tyre_force_mean_{c}_n']:13.0f}   "
              f"{summary[f'tyre_load_variation_{c}']:14.3f}   {1000 * summary[f'susp_travel_peak_{c}_m']:16.1f}   "
              f"{100 * summary[f'airborne_fraction_{c}']:7.1f} %")


def _cmd_params(_args: argparse.Namespace) -> int:
    vp = VehicleParams()
    print("# Vehicle parameters (SI units). Table 2.1 of the thesis plus documented estimates;")
    print("# see plant/vehicle_params.py for the source of each value. Load with --vehicle FILE.")
    print("[vehicle]")
    for f in fields(vp):
        if f.name != "damper":
            print(f"{f.name} = {getattr(vp, f.name)!r}")
    print("\n[vehicle.damper]")
    for f in fields(vp.damper):
        print(f"{f.name} = {getattr(vp.damper, f.name)!r}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineArgumentParser(prog="plant", description="Full-vehicle ride-and-handling plant: simulate the "
                                   "14-DOF vehicle on test roads, export and plot roads.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)

    sim = sub.add_parser("simulate", help="run one scenario and write its channels to Parquet",
                         description="Run one scenario offline (1 kHz RK4 inside, sensors at --rate) and write a "
                         "Parquet table: a 'time' column and one column per channel (DESIGN.md names).")
    sim.add_argument("--road", help=_ROAD_HELP + " (required unless --scenario)")
    sim.add_argument("--speed", type=_speed, help="target speed [km/h]; the driver holds it, or starts from it "
                     "with --speed-profile (required unless --scenario)")
    sim.add_argument("--duration", type=positive_float, default=None, help="simulated time [s] (default 30)")
    sim.add_argument("--scenario", metavar="FILE",
                     help="TOML file with a [scenario] table (road, speed_kmh, duration_s, optional seed and "
                     "steering; see plant/scenario_file.py); replaces --road, --speed, --duration, --seed and "
                     "the steering options, which may then not be given")
    sim.add_argument("--out", required=True, help="output Parquet file")
    sim.add_argument("--vehicle", "--params", dest="params", metavar="FILE",
                     help="vehicle parameter TOML file (see 'plant params'; --params is the old name)")
    add_driving_arguments(sim)
    sim.add_argument("--damper", choices=("passive", "semi-active"), default=None,
                     help="passive = Table 2.1 linear damping (the default); semi-active = current-controlled map "
                          "(the default with --currents)")
    sim.add_argument("--currents", metavar="FILE",
                     help="replay these damper currents, one row per step: a 'plant run --record' file (its "
                          "applied_current_* columns) or a CSV with columns current_fl,current_fr,current_rl,"
                          "current_rr; the run is as long as the file unless --duration is shorter")
    sim.add_argument("--current", type=positive_float, default=None,
                     help="semi-active: constant valve current [A] (default: fail-safe, passive-equivalent)")
    sim.add_argument("--rate", type=positive_float, default=default_contract().cycle_rate_hz,
                     help="sensor output rate [Hz] (default: the DBC's cycle rate, %(default)g)")
    sim.add_argument("--seed", type=_seed, default=None, help="seed of random roads (fatigue, iso8608-*)")
    add_road_repeat_argument(sim)
    sim.add_argument("--plot", help="also write a time plot (PNG)")
    sim.add_argument("--quiet", action="store_true", help="print nothing on success")
    sim.set_defaults(func=_cmd_simulate, parser=sim)

    add_roads_parser(sub, OneLineArgumentParser, positive_float, _seed)

    add_run_parser(sub, _ROAD_HELP, positive_float, _speed)
    add_fmu_parser(sub, _ROAD_HELP, positive_float, _speed, _seed)

    pp = sub.add_parser("params", help="print the default vehicle parameters as TOML",
                        description="Print every vehicle parameter with its default as TOML (units in the names, "
                        "sources in plant/vehicle_params.py). Edit a copy and load it with --vehicle FILE in "
                        "'plant simulate', 'plant run' and 'rig run'.")
    pp.set_defaults(func=_cmd_params)
    return parser


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(_main, argv, (PlantError, DbcError, BusConfigError), "plant", runtime_errors=(NodeFailure,))


if __name__ == "__main__":
    sys.exit(main())
