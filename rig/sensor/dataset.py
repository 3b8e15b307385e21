"""The virtual sensor's dataset, built as the thesis built it (section 2.1, Table 2.2).

Four roads x three speeds, 100 Hz, each run for its Table 2.2 collection time,
the first 10 s dropped (the flat lead-in), all runs concatenated, the rows
shuffled and split 0.6 / 0.2 / 0.2 with a seed. Passive suspension by default,
as the thesis; ``controller`` collects under a semi-active law instead (the
closed loop changes what the sensor sees), with the ECU in its oracle mode so
no trained sensor is needed to make the data that trains one.

Stored as one Parquet table in time order, with a ``scenario`` id and a
``split`` label per row (the shuffle is the label assignment, so a temporal
model and a split by scenario can still use the time order), plus
``manifest.json``: scenarios, seeds, plant version, row counts and a content
hash of the table.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import plant
from common.atomic_io import atomic_path
from ecu.contract import VIRTUAL_SENSOR_INPUTS, VIRTUAL_SENSOR_TARGETS
from plant.driver import Steering
from plant.roads.registry import make_road
from plant.scenario import THESIS_DURATIONS_S, Scenario, SimConfig
from plant.sim_result import SimResult
from plant.simulator import Simulator
from rig.errors import RigError

EXTRA_CHANNELS = ("accel_x", "accel_y", "yaw_angle", "wheel_steer_angle_fl", "wheel_steer_angle_fr",
                  "vehicle_speed")
"""Kept beside the 12 inputs for the ablations (Tables 2.5-2.7)."""
SPLITS = (("train", 0.6), ("val", 0.2), ("test", 0.2))
DROP_FIRST_S = 10.0
ROAD_LENGTH_M = 250.0


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset is made of; stored in its manifest."""

    roads: tuple[str, ...] = tuple(THESIS_DURATIONS_S)
    speeds_kmh: tuple[float, ...] = (10.0, 20.0, 25.0)
    steering: str = "straight"
    controller: str | None = None
    seed: int = 2023
    drop_first_s: float = DROP_FIRST_S

    def scenarios(self) -> list[tuple[str, float, float]]:
        out = []
        for road in self.roads:
            for v in self.speeds_kmh:
                duration = THESIS_DURATIONS_S.get(road, {}).get(v, 30.0)
                out.append((road, v, duration))
        return out


def _run(road_name: str, speed: float, duration: float, spec: DatasetSpec) -> SimResult:
    road = make_road(road_name, length_m=ROAD_LENGTH_M)
    steering = Steering(kind=spec.steering)
    if spec.controller is None:
        sim = Simulator(road, Scenario(speed_kmh=speed, duration_s=duration, steering=steering))
        return sim.run()
    from dbc.contract import load_contract
    from ecu.core import EcuCore
    from rig.bench.closed_loop import run_closed_loop

    sim = Simulator(road, Scenario(speed_kmh=speed, duration_s=duration, steering=steering,
                                   damper_mode="semi-active"))
    return run_closed_loop(sim, EcuCore(None, spec.controller, oracle=True), load_contract(),
                           round(duration * sim.config.output_rate_hz))


def build_dataset(spec: DatasetSpec, progress: Callable[[str], None] | None = None) -> dict[str, np.ndarray]:
    """Simulate every scenario and return the concatenated columns with scenario and split labels."""
    parts = []
    for sid, (road, speed, duration) in enumerate(spec.scenarios()):
        res = _run(road, speed, duration, spec).window(spec.drop_first_s + 1e-6)  # samples after 10.00 s
        cols = {"scenario": np.full(len(res), sid, dtype=np.int64), "time": res["time"]}
        for name in (*VIRTUAL_SENSOR_INPUTS, *EXTRA_CHANNELS, *VIRTUAL_SENSOR_TARGETS):
            cols[name] = res[name]
        parts.append(cols)
        if progress:
            progress(f"{road} {speed:g} km/h")
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    n = data["time"].size
    order = np.random.default_rng(spec.seed).permutation(n)
    split = np.empty(n, dtype=object)
    start = 0
    for i, (name, frac) in enumerate(SPLITS):
        end = n if i == len(SPLITS) - 1 else start + round(frac * n)
        split[order[start:end]] = name
        start = end
    data["split"] = split.astype(str)
    return data


def content_hash(data: dict[str, np.ndarray]) -> str:
    """SHA-256 over the columns' names and bytes: the same data, the same hash, on any machine."""
    h = hashlib.sha256()
    for name in sorted(data):
        h.update(name.encode())
        arr = data[name]
        h.update(arr.astype(str).tobytes() if arr.dtype.kind in "OU" else np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def write_dataset(data: dict[str, np.ndarray], spec: DatasetSpec, out_dir: str | Path) -> Path:
    """``dataset.parquet`` and ``manifest.json`` in ``out_dir`` (both written atomically)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = pa.table({k: pa.array(v) for k, v in data.items()})
    with atomic_path(out / "dataset.parquet") as tmp:
        pq.write_table(table, tmp)
    scen = [{"id": i, "road": r, "speed_kmh": v, "duration_s": d} for i, (r, v, d) in enumerate(spec.scenarios())]
    manifest = {
        "spec": asdict(spec), "scenarios": scen, "plant_version": plant.__version__,
        "rows": int(data["time"].size), "rows_per_split": {s: int(np.sum(data["split"] == s)) for s, _ in SPLITS},
        "inputs": list(VIRTUAL_SENSOR_INPUTS), "targets": list(VIRTUAL_SENSOR_TARGETS),
        "extra_channels": list(EXTRA_CHANNELS), "sample_rate_hz": SimConfig().output_rate_hz,
        "content_hash": content_hash(data),
    }
    with atomic_path(out / "manifest.json") as tmp:
        tmp.write_text(json.dumps(manifest, indent=2) + "\n")
    return out


def load_dataset(data_dir: str | Path) -> tuple[dict[str, np.ndarray], dict]:
    """The table and its manifest; the hash is checked so a changed file is noticed."""
    d = Path(data_dir)
    try:
        manifest = json.loads((d / "manifest.json").read_text())
        table = pq.read_table(d / "dataset.parquet")
    except FileNotFoundError as exc:
        raise DatasetError(f"{d}: not a dataset folder ({Path(exc.filename).name} missing); "
                           "make one with 'rig dataset --out DIR'") from None
    except (ValueError, OSError) as exc:
        raise DatasetError(f"{d}: unreadable dataset ({exc})") from None
    data = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    data["split"] = data["split"].astype(str)
    if content_hash(data) != manifest.get("content_hash"):
        raise DatasetError(f"{d}: dataset.parquet does not match its manifest's content hash; rebuild it")
    return data, manifest


class DatasetError(RigError):
    """A dataset folder is missing, unreadable or inconsistent."""
