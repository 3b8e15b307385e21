"""The road registry: one place that turns a road name or file into a :class:`RoadGrid`.

Names are the four thesis test roads (``parallel``, ``angled``, ``cleats``,
``fatigue``) and the class-mean ISO 8608 random roads ``iso8608-A`` ..
``iso8608-H``; anything ending in ``.crg``, or any other existing file, is read
as OpenCRG. Names are matched case-insensitively.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable
from pathlib import Path

from plant.errors import RoadError
from plant.roads.crg import read_crg
from plant.roads.grid import RoadGrid
from plant.roads.iso8608 import DEFAULT_SEED, ISO8608_CLASSES, iso8608_road
from plant.roads.synthetic import AngledCorrugations, Cleats, FatigueRoad, ParallelCorrugations

_Builder = Callable[[float, int | None], RoadGrid]


def _iso_builder(letter: str) -> _Builder:
    def build(length_m: float, seed: int | None) -> RoadGrid:
        return iso8608_road(letter, length_m, seed=DEFAULT_SEED if seed is None else seed)

    return build


def _fatigue(length_m: float, seed: int | None) -> RoadGrid:
    params = FatigueRoad() if seed is None else FatigueRoad(seed=seed)
    return params.build(length_m)


_BUILDERS: dict[str, _Builder] = {
    # deterministic roads ignore the seed
    "parallel": lambda length_m, _seed: ParallelCorrugations().build(length_m),
    "angled": lambda length_m, _seed: AngledCorrugations().build(length_m),
    "cleats": lambda length_m, _seed: Cleats().build(length_m),
    "fatigue": _fatigue,
    **{f"iso8608-{letter}": _iso_builder(letter) for letter in ISO8608_CLASSES},
}

#: Every road name :func:`make_road` accepts.
ROAD_NAMES: tuple[str, ...] = tuple(_BUILDERS)
_BY_LOWER = {name.lower(): name for name in ROAD_NAMES}


ROAD_MARGIN_M = 20.0


def road_length_for(speed_kmh: float, duration_s: float, wheelbase_m: float = 2.662) -> float:
    """Road length a run needs: start position, the car, the distance driven (+2 %), a margin [m].

    Every command sizes its road with this, so the same run gets the same road (random roads
    depend on their length) whether it is simulated offline, in a closed loop or over the bus.
    """
    return 1.0 + wheelbase_m + speed_kmh / 3.6 * duration_s * 1.02 + ROAD_MARGIN_M


def make_road(spec: str | os.PathLike[str], *, length_m: float = 250.0, seed: int | None = None) -> RoadGrid:
    """Build the road ``spec`` (a name from :data:`ROAD_NAMES` or an OpenCRG file path).

    Args:
        spec: road name, or a path ending in ``.crg`` / naming an existing file.
        length_m: road length including the lead-in [m]; ignored for files.
        seed: random seed for the random roads (``None``: their default); ignored otherwise.
    """
    try:
        length = float(length_m)
    except (TypeError, ValueError):
        length = math.nan
    if not (math.isfinite(length) and length > 0):
        raise RoadError(f"road '{spec}': length_m must be a positive number of metres, got {length_m!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise RoadError(f"road '{spec}': seed must be a whole number >= 0, got {seed!r}")
    text = os.fspath(spec)
    name = _BY_LOWER.get(text.strip().lower())
    if name is None and (text.lower().endswith(".crg") or Path(text).is_file()):
        return read_crg(text)
    if name is None:
        raise RoadError(f"unknown road '{text}': use one of {', '.join(ROAD_NAMES)} or a path to a .crg file")
    return _BUILDERS[name](length, seed)
