"""The road registry: one place that turns a road spec into a :class:`RoadGrid`.

A spec is a family name with optional parameters (``cleats``, ``iso8608-C:seed=3``,
``waves:wavelength_m=12``; :mod:`plant.roads.spec`) or a path to an OpenCRG file. Files are placed
for the run (:mod:`plant.roads.placement`: after a flat lead-in, repeated to length) unless they
already cover it with a lead-in of their own, as the files ``plant roads export`` writes do.

Importing this module registers every family: the thesis roads (:mod:`plant.roads.synthetic`), ISO
8608 (:mod:`plant.roads.iso8608`), :mod:`plant.roads.profiles`, :mod:`plant.roads.obstacles` and
:mod:`plant.roads.mixed`.
"""

from __future__ import annotations

import math
import numbers
import os

import plant.roads.fatigue
import plant.roads.mixed
import plant.roads.obstacles
import plant.roads.profiles
import plant.roads.synthetic  # noqa: F401  (these register the families)
from plant.errors import RoadError
from plant.roads import family as families
from plant.roads.crg import read_crg
from plant.roads.grid import RoadGrid
from plant.roads.lazy import LazyRoad, lazy_from_grid
from plant.roads.placement import Placement, drives_as_is, parse_repeat, place_patch
from plant.roads.spec import parse_road_spec

_THESIS = ("parallel", "angled", "cleats", "fatigue")
#: Every road family a spec may name: the thesis roads, ISO 8608 classes, then the others.
_OTHERS = [n for n in families.names() if n not in _THESIS]
ROAD_NAMES: tuple[str, ...] = (*_THESIS, *(n for n in _OTHERS if n.startswith("iso8608")),
                               *(n for n in _OTHERS if not n.startswith("iso8608")))

ROAD_MARGIN_M = 20.0


def road_length_for(speed_kmh: float, duration_s: float, wheelbase_m: float = 2.662) -> float:
    """Road length a run needs: start position, the car, the distance driven (+2 %), a margin [m].

    Every command sizes its road with this, so the same run gets the same road (random roads
    depend on their length) whether it is simulated offline, in a closed loop or over the bus.
    """
    return 1.0 + wheelbase_m + speed_kmh / 3.6 * duration_s * 1.02 + ROAD_MARGIN_M


DEFAULT_LENGTH_M = 250.0


def make_road(spec: str | os.PathLike[str], *, length_m: float | None = None, seed: int | None = None,
              repeat: str | int = "auto", placement: Placement = Placement(), lazy: bool = False
              ) -> RoadGrid | LazyRoad:
    """Build the road ``spec`` names.

    Args:
        spec: ``FAMILY[:KEY=VALUE,...]`` or a path to an OpenCRG file.
        length_m: road length including the lead-in [m]; a file is placed for a run of this length (at
            least this long). None: 250 m for a family, a file exactly as read (its own u and datum).
        seed: seed of a random family when its spec sets none (``None``: the family's default).
        repeat: how a file shorter than the run is repeated: ``auto``, ``off`` or a number of copies.
        placement: lead-in and ramp of a placed file.
        lazy: a :class:`LazyRoad` (rows computed when asked, bit for bit the same road) for long runs.
    """
    try:
        length = float(DEFAULT_LENGTH_M if length_m is None else length_m)
    except (TypeError, ValueError):
        length = math.nan
    if not (math.isfinite(length) and length > 0):
        raise RoadError(f"road '{spec}': length_m must be a positive number of metres, got {length_m!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        raise RoadError(f"road '{spec}': seed must be a whole number >= 0, got {seed!r}")
    repeat = parse_repeat(repeat)
    parsed = parse_road_spec(spec)
    if parsed.path is not None:
        road = read_crg(parsed.path)
        if length_m is None or (drives_as_is(road, length) and repeat == "auto"):
            return lazy_from_grid(road) if lazy else road
        try:
            return place_patch(road, length, repeat, placement, lazy=lazy)
        except RoadError as exc:
            raise RoadError(f"road file '{parsed.path}': {exc}") from None
    fam = parsed.family
    assert fam is not None
    values = dict(parsed.values)
    if seed is not None and fam.seeded:
        values.setdefault("seed", int(seed))
    try:
        params = fam.make(values)
    except RoadError as exc:
        raise RoadError(f"road '{parsed.text}': {str(exc).split(': ', 1)[-1]}") from None
    return params.lazy(length) if lazy else params.build(length)
