"""Virtual-sensor speed: training time of the four thesis networks, and the ECU's inference latency.

    python benchmarks/sensor_speed.py [--skip-training]

Training: the 12-scenario dataset, 100 epochs per corner, on the CPU (2 threads).
Latency: every model in ecu/models/ through the ECU's own VirtualSensor
(onnxruntime, one thread), one estimate per cycle as the ECU calls it.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from ecu.calibration import EcuCalibration
from ecu.derived_inputs import DerivedInputs, filter_calibration, is_derived
from ecu.domain_guard import DomainGuard, TrainingDomain
from ecu.virtual_sensor import MODELS_DIR, SHIPPED_MODEL, VirtualSensor
from rig.sensor.dataset import DatasetSpec, build_dataset, write_dataset


def latency(model: Path = SHIPPED_MODEL, n: int = 20000) -> None:
    sensor = VirtualSensor.load(model)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(n, len(sensor.input_names)))
    for row in x[:500]:
        sensor.estimate(row)
    t = np.empty(n)
    for i, row in enumerate(x):
        t0 = time.perf_counter()
        sensor.estimate(row)
        t[i] = time.perf_counter() - t0
    us = t * 1e6
    print(f"{model.name}: 4 corners per ECU cycle ({n} cycles): p50 {np.percentile(us, 50):.1f} us, "
          f"p99 {np.percentile(us, 99):.1f} us, max {us.max():.0f} us")
    if any(is_derived(name) for name in sensor.input_names):
        with_ecu_side(model, sensor, n)


def with_ecu_side(model: Path, sensor: VirtualSensor, n: int) -> None:
    """The same, plus what the ECU computes for such a model each cycle: the derived inputs (its
    quarter-car filter, the wheelbase preview) and the out-of-domain guard's check of the inputs and the estimate."""
    cal = EcuCalibration()
    derived = DerivedInputs(sensor.input_names, cal, filter_calibration(sensor.metadata))
    guard = DomainGuard(TrainingDomain.from_metadata(sensor.metadata), sensor.input_names, None, cal)
    rng = np.random.default_rng(1)
    bus = [name for name in sensor.input_names if not is_derived(name)]
    rows = [dict(zip(bus, rng.normal(size=len(bus)) * 0.1, strict=True)) for _ in range(n)]
    for r in rows:
        r.update(dict.fromkeys(("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr"), 40.0))
    currents = np.full(4, 0.815)
    t = np.empty(n)
    for i, signals in enumerate(rows):
        t0 = time.perf_counter()
        full = {**signals, **derived.update(signals, currents)}
        est = sensor.estimate(np.array([full[name] for name in sensor.input_names]))
        derived.record(est.zu_dot)  # the wheelbase preview's history, as the ECU keeps it
        guard.check(full, est.zu_dot)
        t[i] = time.perf_counter() - t0
    us = t[500:] * 1e6
    print(f"{model.name} with the ECU's derived inputs and guard ({n - 500} cycles): p50 "
          f"{np.percentile(us, 50):.1f} us, p99 {np.percentile(us, 99):.1f} us, max {us.max():.0f} us")


def training() -> None:
    from rig.sensor.dataset import load_dataset
    from rig.sensor.pipeline import train_corner_models

    with tempfile.TemporaryDirectory() as d:
        spec = DatasetSpec()
        t0 = time.perf_counter()
        write_dataset(build_dataset(spec), spec, Path(d) / "ds")
        t_data = time.perf_counter() - t0
        data, manifest = load_dataset(Path(d) / "ds")
        t0 = time.perf_counter()
        rows = train_corner_models(data, manifest, Path(d) / "models")
        t_train = time.perf_counter() - t0
    print(f"dataset (12 scenarios, {manifest['rows']} samples): {t_data:.1f} s")
    print(f"training the four thesis networks (100 epochs each, {manifest['rows_per_split']['train']} training "
          f"samples): {t_train:.1f} s; test RMSE " + ", ".join(f"{m.corner.upper()} {m.test_rmse:.4f}" for m in rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-training", action="store_true")
    args = ap.parse_args()
    for folder in sorted(p for p in MODELS_DIR.iterdir() if p.is_dir()):  # every shipped model
        files = sorted(folder.glob("*.onnx"))
        latency(folder if (folder / "fl.onnx").exists() or len(files) != 1 else files[0])
    if not args.skip_training:
        training()


if __name__ == "__main__":
    main()
