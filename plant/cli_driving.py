"""Command-line options for driving situations: the manoeuvre, the speed profile, the vehicle variant.

Shared by ``plant simulate`` and ``plant run``:

    --steer straight|sine|lane-change|circle|series   (omitted: the wheel held at zero, open loop)
    --path-start M, --lane-offset M, --circle-radius M
    --speed-profile constant|accelerate|brake|FILE.csv, --speed-to KMH, --speed-rate M/S^2
    --payload-kg KG, --tyre-stiffness-factor F

Omitting ``--steer`` keeps today's open-loop zero steering on purpose: it is the
thesis's data, and what the rig's in-process runs use, so a bench run over the bus
(which starts ``plant run`` without ``--steer``) stays equal to them. ``--steer
straight`` is the closed-loop lane keeper. A wrong combination is a one-line
:class:`~plant.errors.PlantError` (exit code 2).
"""

from __future__ import annotations

import argparse
import math

from common.cli import positive_float
from plant.driver import STEERING_KINDS, Steering, load_steering_csv
from plant.errors import PlantError
from plant.speed_profile import ACCELERATE_MPS2, BRAKE_MPS2, SpeedProfile, load_speed_csv
from plant.vehicle_params import PAYLOAD_HEIGHT_M, PAYLOAD_X_FROM_FRONT_AXLE_M, VehicleParams, load_vehicle_params

#: (dest, flag) of every steering option: a scenario file replaces them all.
STEERING_OPTIONS = (("steer", "--steer"), ("steer_file", "--steer-file"), ("steer_amplitude", "--steer-amplitude"),
                    ("steer_frequency", "--steer-frequency"), ("path_start", "--path-start"),
                    ("lane_offset", "--lane-offset"), ("circle_radius", "--circle-radius"))
_KIND_OPTIONS = {"steer_amplitude": ("--steer-amplitude", ("sine",)),
                 "steer_frequency": ("--steer-frequency", ("sine",)),
                 "steer_file": ("--steer-file", ("series",)),
                 "path_start": ("--path-start", ("lane-change", "circle")),
                 "lane_offset": ("--lane-offset", ("lane-change",)),
                 "circle_radius": ("--circle-radius", ("circle",))}
SPEED_PROFILES = ("constant", "accelerate", "brake")


def finite_float(text: str) -> float:
    """argparse type: any finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
    return v


def non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text}")
    return v


def add_steering_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steer", choices=STEERING_KINDS, default=None,
                        help="manoeuvre: straight (the lane keeper holds y = 0), sine (open loop, 15 deg 0.5 Hz at "
                        "the wheel), lane-change (ISO 3888-1 double lane change, closed loop), circle (steady "
                        "circular driving, closed loop), series (--steer-file). Omitted: the wheel held at zero, "
                        "open loop, as in the thesis data (the car drifts slowly on rough roads)")
    parser.add_argument("--steer-file", help="series: CSV of the steering-wheel angle, header time_s,angle_deg")
    parser.add_argument("--steer-amplitude", type=float, default=None,
                        help="sine amplitude at the wheel [deg] (default 15)")
    parser.add_argument("--steer-frequency", type=positive_float, default=None,
                        help="sine frequency [Hz] (default 0.5)")
    parser.add_argument("--path-start", type=finite_float, default=None, metavar="M",
                        help="lane-change, circle: road x where the manoeuvre begins [m] (default 20, after the "
                        "15 m flat lead-in)")
    parser.add_argument("--lane-offset", type=finite_float, default=None, metavar="M",
                        help="lane-change: lateral offset of the side lane, positive left [m] (default 3.5; the "
                        "roads are 4 m wide: beyond, the tyres see the road's edge)")
    parser.add_argument("--circle-radius", type=finite_float, default=None, metavar="M",
                        help="circle: radius [m], positive turns left, negative right (default 40); the circle "
                        "leaves the road's width, where the tyres see the road's edge column")


def add_speed_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--speed-profile", default=None, metavar="PROFILE",
                        help="target speed over time: constant (default, --speed throughout), accelerate (hold "
                        f"--speed 2 s, then +{ACCELERATE_MPS2:g} m/s^2 to --speed-to, default --speed + 30), brake "
                        f"(hold 2 s, then -{BRAKE_MPS2:g} m/s^2 to --speed-to, default 0), or FILE.csv with header "
                        "time_s,speed_kmh (linear between points, held after the last; its first row at 0 s must "
                        "be --speed)")
    parser.add_argument("--speed-to", type=non_negative_float, default=None, metavar="KMH",
                        help="accelerate, brake: final speed [km/h]")
    parser.add_argument("--speed-rate", type=positive_float, default=None, metavar="M/S^2",
                        help="accelerate, brake: rate of the speed change [m/s^2]")


def add_vehicle_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--payload-kg", type=non_negative_float, default=0.0, metavar="KG",
                        help=f"payload on the sprung mass (default 0), a point mass {PAYLOAD_X_FROM_FRONT_AXLE_M:g} m "
                        f"behind the front axle and {PAYLOAD_HEIGHT_M:g} m up (rear seats and boot): moves the CoG "
                        "back and up and adds its inertia (plant/vehicle_params.py)")
    parser.add_argument("--tyre-stiffness-factor", type=positive_float, default=1.0, metavar="F",
                        help="scale the tyres' vertical stiffness (default 1; e.g. 0.85 for under-inflated tyres)")


def add_driving_arguments(parser: argparse.ArgumentParser) -> None:
    """All of the above on one subcommand."""
    add_steering_arguments(parser)
    add_speed_arguments(parser)
    add_vehicle_arguments(parser)


def steering_from_args(args: argparse.Namespace) -> Steering:
    """The steering programme the options ask for (open-loop zero steering when --steer is omitted)."""
    kind = args.steer
    for dest, (flag, kinds) in _KIND_OPTIONS.items():
        if getattr(args, dest) is not None and kind not in kinds:
            raise PlantError(f"{flag} goes with --steer {' or '.join(kinds)}")
    if kind is None:
        return Steering()
    if kind == "series":
        if not args.steer_file:
            raise PlantError("--steer series needs --steer-file FILE.csv (columns: time_s, angle_deg)")
        return load_steering_csv(args.steer_file)
    options = {"amplitude_deg": args.steer_amplitude, "frequency_hz": args.steer_frequency,
               "path_start_x_m": args.path_start, "lane_offset_m": args.lane_offset,
               "circle_radius_m": args.circle_radius}
    given = {k: v for k, v in options.items() if v is not None}
    return Steering(kind=kind, lane_keeping=kind == "straight", **given)


def speed_profile_from_args(args: argparse.Namespace, start_kmh: float) -> SpeedProfile:
    """The speed profile the options ask for, starting at ``start_kmh``."""
    name = args.speed_profile or "constant"
    ramp = name in ("accelerate", "brake")
    if not ramp:
        for value, flag in ((args.speed_to, "--speed-to"), (args.speed_rate, "--speed-rate")):
            if value is not None:
                raise PlantError(f"{flag} goes with --speed-profile accelerate or brake")
    if name == "constant":
        return SpeedProfile()
    if name == "accelerate":
        return SpeedProfile.accelerate(start_kmh, args.speed_to, args.speed_rate or ACCELERATE_MPS2)
    if name == "brake":
        return SpeedProfile.brake(start_kmh, args.speed_to, args.speed_rate or BRAKE_MPS2)
    if not name.lower().endswith(".csv"):
        raise PlantError(f"--speed-profile '{name}': use {', '.join(SPEED_PROFILES)} or a FILE.csv")
    return load_speed_csv(name)


def vehicle_from_args(args: argparse.Namespace) -> VehicleParams:
    """--vehicle (or the defaults), then the payload and the tyre stiffness factor."""
    vehicle = load_vehicle_params(args.params) if args.params else VehicleParams()
    return vehicle.with_payload(args.payload_kg).with_tyre_stiffness_factor(args.tyre_stiffness_factor)
