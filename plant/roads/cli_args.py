"""The ``--road-repeat`` option, shared by every command that drives a road file."""

from __future__ import annotations

import argparse

from plant.errors import RoadError
from plant.roads.placement import parse_repeat

REPEAT_HELP = ("how a road file shorter than the run is repeated: auto (default: as many mirrored copies as the "
               "run needs), N copies, or off (refuse a short file, saying both lengths)")


def repeat_arg(text: str) -> str | int:
    """argparse type of ``--road-repeat``."""
    try:
        return parse_repeat(text)
    except RoadError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_road_repeat_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--road-repeat", type=repeat_arg, default="auto", metavar="auto|N|off", help=REPEAT_HELP)
