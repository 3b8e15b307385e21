"""A model's agreement limit for the ECU's guard, measured on the corpus scenarios it was validated on.

    python -m rig.sensor.guard_limit MODEL.onnx --corpus DIR [--seed 0]

Why per model: the guard (ecu/domain_guard.py) distrusts an estimate whose RMS distance from the
ECU's passive-damped quarter-car filter, over a 50-cycle window, exceeds ``limit + 3 x RMS(filter)``.
A fixed 0.3 m/s suits sensors no better than the filter; a sensor that is right where the filter
is not (``hybrid-preview`` under the thesis's soft linear skyhook on angled cleats at 25 km/h: the
wheels move 0.76 m/s RMS and the filter errs by 0.71 m/s) crosses it on a healthy car, while
loosening it for every model let the thesis-road networks harm comfort on roads the 0.3 m/s had
caught (8 m waves at 30 km/h: +5.7 % a_w). So each corpus model carries its own limit in its
``training_domain`` (``agreement_abs_limit_mps``): the largest excess over its validation scenarios
(a tenth of the corpus, never an evaluation set), its own estimates fed back as in the ECU, times
``MARGIN``, and never below the default.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from ecu.derived_inputs import KF_INPUTS, filter_calibration
from ecu.domain_guard import GuardConfig
from ecu.errors import ModelError
from ecu.virtual_sensor import VirtualSensor
from ecu.wheelbase_preview import PREVIEW_INPUTS
from rig.errors import RigError

MARGIN = 1.5
"""Head room over the largest excess seen on the validation scenarios. 1.25 gave ``hybrid-preview`` 0.398
m/s, and the guard tripped on a healthy car in the loop (angled cleats at 25 km/h under the thesis's
linear skyhook, which needs 0.415 m/s): the corpus's closed-loop runs are not as soft as that law."""
LIMIT_KEY = "agreement_abs_limit_mps"


def window_excess(est: np.ndarray, ref: np.ndarray, window: int, rel: float) -> float:
    """Max over ``window``-row windows and corners of RMS(est - ref) - rel * RMS(ref) [m/s] (rows (n, 4))."""
    ok = np.isfinite(est).all(axis=1)
    est, ref = est[ok], ref[ok]
    if len(est) < window:
        return 0.0
    c_d = np.vstack([np.zeros(4), np.cumsum((est - ref) ** 2, axis=0)])
    c_r = np.vstack([np.zeros(4), np.cumsum(ref ** 2, axis=0)])
    d = np.sqrt(np.maximum(c_d[window:] - c_d[:-window], 0.0) / window)
    r = np.sqrt(np.maximum(c_r[window:] - c_r[:-window], 0.0) / window)
    return float(np.max(d - rel * r))


def validation_excess(model: str | Path, corpus_dir: str | Path, indices: Iterable[int],
                      cfg: GuardConfig | None = None) -> float:
    """The largest :func:`window_excess` of ``model`` over the corpus scenarios ``indices`` (noise on)."""
    from rig.sensor.corpus_data import finished_scenarios, scenario_columns
    from rig.sensor.evaluate import predict

    cfg = cfg or GuardConfig()
    root = Path(corpus_dir)
    files = {int(s["index"]): s["file"] for s in finished_scenarios(root)}
    sensor = VirtualSensor.load(model)
    names = [n for n in sensor.input_names if n not in PREVIEW_INPUTS]  # fed back from its own estimates
    qc = filter_calibration(sensor.metadata, model)  # the filter the model reads is the one the ECU's guard reuses
    worst = 0.0
    for i in indices:
        cols = scenario_columns(root / files[int(i)], int(i), True, (*names, *KF_INPUTS), qc=qc)
        sensor.reset()
        est = predict(sensor, cols)
        ref = np.column_stack([cols[k] for k in KF_INPUTS])
        worst = max(worst, window_excess(est, ref, cfg.window_cycles, cfg.rel_limit))
    return worst


def corpus_ids(corpus_dir: str | Path) -> np.ndarray:
    """The indices of the corpus scenarios training uses (finished, not on an evaluation road), in order."""
    from rig.sensor.corpus_data import evaluation_roads, finished_scenarios
    from rig.sensor.provenance import road_realisation

    banned = evaluation_roads()
    return np.array([int(s["index"]) for s in finished_scenarios(Path(corpus_dir))
                     if road_realisation(s["spec"]["road"]) not in banned], dtype=np.int64)


def limit_from_excess(excess: float, cfg: GuardConfig | None = None) -> float:
    return max((cfg or GuardConfig()).abs_limit_mps, MARGIN * excess)


def write_limit(model: str | Path, limit: float) -> None:
    """Set ``training_domain.agreement_abs_limit_mps`` in the model's ONNX metadata (the file rewritten atomically)."""
    import onnx

    from rig.sensor.export import save_onnx

    m = onnx.load(str(model))
    props = {p.key: p for p in m.metadata_props}
    if "training_domain" not in props:
        raise RigError(f"{model}: no training_domain in its metadata; only corpus-trained models carry a limit")
    dom = json.loads(props["training_domain"].value)
    dom[LIMIT_KEY] = round(float(limit), 4)
    props["training_domain"].value = json.dumps(dom)
    save_onnx(m, model)


def main(argv: list[str] | None = None) -> int:
    from rig.sensor.corpus_data import split_by_scenario

    ap = argparse.ArgumentParser(prog="python -m rig.sensor.guard_limit", description=__doc__.split("\n")[0])
    ap.add_argument("model", help="corpus-trained ONNX model (rewritten with its limit)")
    ap.add_argument("--corpus", required=True, help="the corpus it was trained on")
    ap.add_argument("--seed", type=int, default=0, help="its training seed (picks the validation scenarios)")
    args = ap.parse_args(argv)
    try:
        val = np.unique((sid := corpus_ids(args.corpus))[split_by_scenario(sid, args.seed)])
        excess = validation_excess(args.model, args.corpus, val.tolist())
        limit = limit_from_excess(excess)
        write_limit(args.model, limit)
    except (RigError, ModelError, OSError) as exc:
        print(f"guard_limit: {exc}", file=sys.stderr)
        return 2
    print(f"{args.model}: largest excess over {val.size} validation scenarios {excess:.3f} m/s; "
          f"agreement limit {limit:.3f} m/s written to its training_domain")
    return 0


if __name__ == "__main__":
    sys.exit(main())
