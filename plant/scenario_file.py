"""Scenario files: one run described in TOML, read by ``plant simulate --scenario FILE``.

    [scenario]
    road = "cleats"        # a road name ('plant roads list') or a .crg path, relative to this file
    speed_kmh = 20.0       # the speed the driver holds, >= 0
    duration_s = 30.0      # simulated time, > 0
    seed = 7               # optional: seed of random roads (fatigue, iso8608-*)
    steering = "sine"      # optional: "straight" (default) or "sine" (15 deg, 0.5 Hz), or a table:

    [scenario.steering]
    kind = "sine"          # straight, sine or series
    amplitude_deg = 10.0   # sine: amplitude at the steering wheel [deg]
    frequency_hz = 0.3     # sine [Hz]
    start_s = 2.0          # sine: straight before this time [s]
    file = "steer.csv"     # series: CSV with time_s,angle_deg, relative to this file

The file describes the manoeuvre only; how the car is built and recorded (``--params``,
``--damper``, ``--rate``, ``--out``) stays on the command line. Loading is strict: a missing
file, bad TOML, an unknown key, a wrong type or an out-of-range value is a one-line
:class:`~plant.errors.ScenarioError` that names the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from common.toml_files import read_toml
from plant.driver import STEERING_KINDS, Steering, load_steering_csv
from plant.errors import ScenarioError
from plant.roads.registry import ROAD_NAMES
from plant.scenario import Scenario

_REQUIRED = ("road", "speed_kmh", "duration_s")
_OPTIONAL = ("seed", "steering")
_STEERING_KEYS = ("kind", "amplitude_deg", "frequency_hz", "start_s", "file")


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
    text = _text(path, "road", value)
    if text.lower() in {n.lower() for n in ROAD_NAMES}:
        return text
    road = Path(text).expanduser()
    if not road.is_absolute():
        road = path.parent / road
    if not road.is_file():
        if text.lower().endswith(".crg"):
            raise ScenarioError(f"{path}: road file {road} not found")
        raise ScenarioError(f"{path}: unknown road '{text}'; use one of {', '.join(ROAD_NAMES)} or a .crg path")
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
    if kind == "straight" and set(value) - {"kind"}:
        raise ScenarioError(f"{path}: straight steering takes no {', '.join(sorted(set(value) - {'kind'}))}")
    numbers = {k: _number(path, f"steering.{k}", value[k]) for k in ("amplitude_deg", "frequency_hz", "start_s")
               if k in value}
    try:
        return Steering(kind=kind, **numbers)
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
    steering = _steering(path, table.get("steering", "straight"))
    try:
        Scenario(speed_kmh=speed, duration_s=duration, steering=steering)  # the same range checks as a run
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    return ScenarioFile(path=path, road=_road(path, table["road"]), speed_kmh=speed, duration_s=duration, seed=seed,
                        steering=steering)
