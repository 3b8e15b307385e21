"""Scenario files: one run described in TOML, read by ``plant simulate --scenario FILE``.

    [scenario]
    road = "cleats"        # a road name ('plant roads list') or a .crg path, relative to this file
    speed_kmh = 20.0       # the speed the driver holds, >= 0
    duration_s = 30.0      # simulated time, > 0
    seed = 7               # optional: seed of random roads (fatigue, iso8608-*)
    steering = "sine"      # optional: a kind (below) with its defaults, or a table:

    [scenario.steering]
    kind = "sine"          # straight, sine, lane-change, circle or series
    amplitude_deg = 10.0   # sine: amplitude at the steering wheel [deg]
    frequency_hz = 0.3     # sine [Hz]
    start_s = 2.0          # sine: straight before this time [s]
    file = "steer.csv"     # series: CSV with time_s,angle_deg, relative to this file
    lane_keeping = false   # straight: true (default) keeps y = 0 by closed-loop steering
    path_start_x_m = 20.0  # lane-change, circle: where the manoeuvre begins on the road [m]
    lane_offset_m = 3.5    # lane-change: lateral offset, positive to the left [m]
    circle_radius_m = 40.0 # circle: radius, positive turning left [m]

Without ``steering`` the wheel is held at zero, open loop (the thesis's data: the
car drifts slowly on rough roads); ``"straight"`` keeps the lane, as ``--steer
straight`` does on the command line (``lane_keeping = false`` holds the wheel instead).

The file describes the manoeuvre only; how the car is built and recorded (``--vehicle``,
``--damper``, ``--rate``, ``--out``) stays on the command line. Loading is strict: a missing
file, bad TOML, an unknown key, a wrong type or an out-of-range value is a one-line
:class:`~plant.errors.ScenarioError` that names the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import plant.roads.registry  # noqa: F401  (registers the road families)
from common.toml_files import read_toml
from plant.driver import STEERING_KINDS, Steering, load_steering_csv
from plant.errors import RoadError, ScenarioError
from plant.roads import family as road_family
from plant.roads.spec import parse_road_spec
from plant.scenario import Scenario

_REQUIRED = ("road", "speed_kmh", "duration_s")
_OPTIONAL = ("seed", "steering")
_STEERING_KEYS = ("kind", "amplitude_deg", "frequency_hz", "start_s", "file", "lane_keeping", "path_start_x_m",
                  "lane_offset_m", "circle_radius_m")
_KIND_KEYS = {"straight": ("lane_keeping",), "sine": ("amplitude_deg", "frequency_hz", "start_s"),
              "lane-change": ("path_start_x_m", "lane_offset_m"), "circle": ("path_start_x_m", "circle_radius_m")}


@dataclass(frozen=True)
class ScenarioFile:
    """What a scenario file asks for; ``road`` is a road name or the resolved path of a .crg file.

    ``path`` is None when the same is given by command-line options.
    """

    path: Path | None
    road: str
    speed_kmh: float
    duration_s: float
    seed: int | None
    steering: Steering


def _number(path: Path, key: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{path}: '{key}' must be a finite number, got {value!r}")
    return float(value)


def _text(path: Path, key: str, value: object) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ScenarioError(f"{path}: '{key}' must be a non-empty string, got {value!r}")
    return value.strip()


def _unknown(path: Path, table: dict, allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ScenarioError(f"{path}: unknown key(s) {', '.join(unknown)} in {where}; allowed: {', '.join(allowed)}")


def _road(path: Path, value: object) -> str:
    """A road spec as written (a family, with parameters), or a file path relative to the scenario file."""
    text = _text(path, "road", value)
    head = text.partition(":")[0]
    if road_family.find(head) is not None:
        try:
            parse_road_spec(text)
        except RoadError as exc:
            raise ScenarioError(f"{path}: {exc}") from None
        return text
    road = Path(text).expanduser()
    if not road.is_absolute():
        road = path.parent / road
    if not road.is_file():
        if text.lower().endswith(".crg"):
            raise ScenarioError(f"{path}: road file {road} not found")
        try:
            parse_road_spec(text)
        except RoadError as exc:
            raise ScenarioError(f"{path}: {exc}") from None
    return str(road)


def _steering(path: Path, value: object) -> Steering:
    if isinstance(value, str):
        value = {"kind": value}
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: 'steering' must be a string ({', '.join(STEERING_KINDS)}) or a table, "
                            f"got {value!r}")
    _unknown(path, value, _STEERING_KEYS, "[scenario.steering]")
    kind = _text(path, "steering.kind", value.get("kind", "straight"))
    if kind not in STEERING_KINDS:
        raise ScenarioError(f"{path}: unknown steering '{kind}'; use one of {', '.join(STEERING_KINDS)}")
    if kind == "series":
        if "file" not in value:
            raise ScenarioError(f"{path}: series steering needs 'file' (a CSV with time_s,angle_deg)")
        extra = sorted(set(value) - {"kind", "file"})
        if extra:
            raise ScenarioError(f"{path}: series steering takes only 'file', not {', '.join(extra)}")
        csv = Path(_text(path, "steering.file", value["file"])).expanduser()
        return load_steering_csv(csv if csv.is_absolute() else path.parent / csv)
    if "file" in value:
        raise ScenarioError(f"{path}: 'file' goes with kind = \"series\"")
    extra = sorted(set(value) - {"kind", *_KIND_KEYS[kind]})
    if extra:
        raise ScenarioError(f"{path}: {kind} steering takes no {', '.join(extra)}")
    options: dict[str, object] = {k: _number(path, f"steering.{k}", value[k]) for k in _KIND_KEYS[kind]
                                  if k in value and k != "lane_keeping"}
    if kind == "straight":
        keep = value.get("lane_keeping", True)
        if not isinstance(keep, bool):
            raise ScenarioError(f"{path}: 'steering.lane_keeping' must be true or false, got {keep!r}")
        options["lane_keeping"] = keep
    try:
        return Steering(kind=kind, **options)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def load_scenario_file(path: str | Path) -> ScenarioFile:
    """Read and check a scenario TOML file (a ``[scenario]`` table; see the module docstring)."""
    path = Path(path)
    doc = read_toml(path, ScenarioError)
    if "scenario" not in doc:
        raise ScenarioError(f"{path}: no [scenario] table")
    _unknown(path, doc, ("scenario",), "the file")
    table = doc["scenario"]
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: [scenario] must be a table")
    _unknown(path, table, _REQUIRED + _OPTIONAL, "[scenario]")
    missing = [k for k in _REQUIRED if k not in table]
    if missing:
        raise ScenarioError(f"{path}: [scenario] needs {', '.join(missing)}")
    speed = _number(path, "speed_kmh", table["speed_kmh"])
    duration = _number(path, "duration_s", table["duration_s"])
    seed = table.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f"{path}: 'seed' must be a whole number >= 0, got {seed!r}")
    steering = _steering(path, table["steering"]) if "steering" in table else Steering()
    try:
        Scenario(speed_kmh=speed, duration_s=duration, steering=steering)  # the same range checks as a run
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return ScenarioFile(path=path, road=_road(path, table["road"]), speed_kmh=speed, duration_s=duration, seed=seed,
                        steering=steering)
