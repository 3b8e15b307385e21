"""What ``rig run`` and ``rig up`` check before any process starts: every file and name the run needs, the rate.

A misspelt road, a broken model, a bad parameter file, a DBC that does not load or an FMU whose map does
not fit are refused in one line within a second, instead of after the hub, logger and ECU have started.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dbc.contract import default_contract


def _resolve_rate(args: argparse.Namespace) -> None:
    """No --rate: the DBC's cycle rate (or an FMU's fixed step); warn if the contract cannot carry the rate."""
    from dbc.bus_load import bus_load
    from dbc.contract import load_contract

    contract = load_contract(args.dbc) if args.dbc else default_contract()
    if args.rate is None and args.fmu:
        from plant.fmu.fmu_description import fixed_step_s, read_description

        step = fixed_step_s(read_description(Path(args.fmu)))
        args.rate = 1.0 / step if step else None
    if args.rate is None:
        args.rate = contract.cycle_rate_hz
    load = bus_load(contract, rate_hz=args.rate)
    if load > 1.0:
        print(f"rig: warning: at {args.rate:g} Hz {contract.path.name} needs {load:.0%} of its bus (worst case; "
              "the hub does not limit it, a real bus would)" + ("; dbc/suspension_fd.dbc carries the same signals "
              "over CAN FD" if not contract.is_fd else ""), file=sys.stderr, flush=True)


def check_before_start(args: argparse.Namespace) -> None:
    """Refuse a misspelt road, a broken model or a bad parameter file at once, before any process starts."""
    import plant.roads.registry  # noqa: F401  (registers the road families)
    from plant.errors import RoadError
    from plant.roads.spec import parse_road_spec

    if args.dbc:
        from dbc.contract import load_contract
        load_contract(args.dbc)
    if getattr(args, "trace", None) and args.mode != "lockstep":
        args.parser.error("--trace marks lock-step steps only: drop it, or give --mode lockstep")
    _resolve_rate(args)
    if args.fmu:
        _check_fmu(args)
    else:
        missing = [flag for flag, value in (("--road", args.road), ("--speed", args.speed)) if value is None]
        if missing:
            args.parser.error(f"the following arguments are required: {', '.join(missing)} (or --fmu MODEL.fmu)")
        spec = parse_road_spec(args.road)  # a family name with a "did you mean", and its parameters
        if spec.path is not None and not spec.path.is_file():
            raise RoadError(f"{spec.path}: road file not found")
    if args.model and args.model != "none":
        from ecu.domain_guard import policy_warning
        from ecu.virtual_sensor import VirtualSensor

        sensor = VirtualSensor.load(args.model)
        warning = None if args.oracle or args.no_guard else policy_warning(sensor.metadata, args.controller)
        if warning:
            print(f"rig: warning: {warning}", file=sys.stderr, flush=True)
    if args.params:
        from ecu.controllers import load_controller_params
        load_controller_params(args.params, args.controller)
    if args.vehicle:
        from plant.vehicle_params import load_vehicle_params  # numba: only when there is a file to check
        load_vehicle_params(args.vehicle)


def _check_fmu(args: argparse.Namespace) -> None:
    """--fmu: the map against the FMU and the DBC, before any process starts (what plant run checks)."""
    given = [flag for flag, value in (("--road", args.road), ("--speed", args.speed), ("--vehicle", args.vehicle),
                                      ("--seed", args.seed)) if value is not None]
    if given:
        args.parser.error(f"{', '.join(given)}: with --fmu the FMU is the car (its parameters: the map's "
                          "[parameters])")
    if not args.fmu_map:
        args.parser.error("--fmu needs --map MAP.toml")
    from dbc.contract import default_contract, load_contract
    from plant.fmu.channel_map import load_map
    from plant.fmu.fmu_description import check_map

    check_map(args.fmu, load_map(args.fmu_map), load_contract(args.dbc) if args.dbc else default_contract(),
              args.rate)


def tuned_setting(args: argparse.Namespace) -> dict[str, float] | None:
    """--tuned MODE: the shipped tuned setting of --controller for MODE (None without --tuned); a law without one,
    or --controller-params as well, is a one-line usage error before any process starts."""
    if not getattr(args, "tuned", None):
        return None
    if args.params:
        args.parser.error("give --controller-params FILE or --tuned MODE, not both")
    from rig.comfort.tuned import load_tuned

    tuned = load_tuned()
    if args.controller not in tuned.laws:
        args.parser.error(f"--tuned {args.tuned}: controller '{args.controller}' has no tuned setting; tuned laws: "
                          f"{', '.join(tuned.laws)} (the proposed one for {args.tuned}: "
                          f"{tuned.proposed_law(args.tuned)})")
    record = tuned.laws[args.controller][args.tuned]
    if not record["meets_limits"] and not getattr(args, "quiet", False):  # runs, but the user should know
        breaking, n = record.get("scenarios_breaking", 1), len(tuned.tuned_on)
        cap = record.get("search", {}).get("max_oracle_gap_pct")
        what = ("the mode's limits" if cap is None
                else f"the mode's limits or its {cap:g} % cap on the gap to its oracle twin")
        print(f"rig run: note: {args.controller}'s {args.tuned} setting is its best on the tuning set but breaks "
              f"{what} on {breaking} of its {n} scenarios (no setting its search visited met them); the {args.tuned} "
              f"mode's proposed law is {tuned.proposed_law(args.tuned)}", file=sys.stderr)
    return tuned.params(args.controller, args.tuned)
