"""A virtual sensor's training data from a ``rig corpus`` folder: many roads, speeds, cars and damper policies.

Why not the thesis dataset: twelve passive runs on four roads teach a network those roads; it
then fails on any other (R^2 below 0 on most held-out corners). The corpus draws road families,
speeds 5-100 km/h, manoeuvres, payloads, tyre stiffnesses and damper policies (rig/corpus/).

Built here, per corpus scenario, in time order:

* the sensor channels with the ``production`` error profile (plant/sensor_profiles.py), each run
  its own biases and noise, unless ``noise`` is off;
* the derived inputs the ECU computes itself (ecu/derived_inputs.py) from those noisy channels and
  the currents the policy commanded (the passive car's linear dampers count as the
  passive-equivalent current, which is what the ECU commands in FAILSAFE);
* the targets, exact.

Excluded by construction: a scenario whose road realisation is a road of the ``thesis``,
``tuning`` or ``held-out`` set is dropped (the corpus's distribution never draws one; this makes
it a checked property, not a hope). The models' metadata list every training scenario
(rig/sensor/provenance.py), so an evaluation still marks any overlap in-sample.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from common.stats import rms
from ecu.calibration import EcuCalibration
from ecu.contract import VIRTUAL_SENSOR_TARGETS
from ecu.derived_inputs import SPEED_INPUT, derived_columns
from ecu.quarter_car_filter import QuarterCarCalibration
from ecu.wheelbase_preview import PREVIEW_INPUTS, preview_columns
from plant.sensor_profiles import apply_to_columns, sensor_profile
from plant.sim_result import read_parquet
from rig.errors import RigError
from rig.sensor.provenance import road_realisation

EVALUATION_SETS = ("thesis", "tuning", "held-out")
DROP_FIRST_S = 0.5
"""The first half second of a corpus run is not used: the ECU's filters start from rest there."""


class CorpusDataError(RigError, ValueError):
    """The corpus folder cannot give training data; one line for the user."""


@dataclass(frozen=True)
class CorpusData:
    """Columns of every usable corpus scenario, concatenated in time order, with a ``scenario`` id."""

    columns: dict[str, np.ndarray]
    scenarios: list[dict]
    """Per kept scenario: index, road, speed_kmh, policy, payload_kg, tyre_stiffness_factor."""
    excluded: list[str]
    """Roads dropped because they are roads of an evaluation set."""
    noise: bool
    preview_noise: str = "fixed"
    """How the training preview's noise was sized (:data:`PREVIEW_NOISES`)."""
    exact_share: float = 0.0
    """The share of scenarios drawn to keep exact sensor signals although ``noise`` is on (:func:`exact_scenario`)."""
    filter_accel_std_mps2: float = QuarterCarCalibration().accel_std_mps2
    """The corner-acceleration noise the derived-input filters assumed (ecu/derived_inputs.FILTER_ACCEL_STD_KEY)."""


def evaluation_roads() -> frozenset[str]:
    """Every road realisation of the evaluation sets."""
    from rig.comfort.sets import scenarios

    return frozenset(road_realisation(sc.road) for name in EVALUATION_SETS for sc in scenarios(name))


def scenario_columns(path: Path, index: int, noise: bool, names: Sequence[str],
                     cal: EcuCalibration | None = None, preview_noise: str = "fixed",
                     qc: QuarterCarCalibration | None = None) -> dict[str, np.ndarray]:
    """One corpus run as the ECU would have seen it: noisy sensors, derived inputs (their filters ``qc``), exact
    targets."""
    cal = cal or EcuCalibration()
    res = read_parquet(path)
    cols = {n: res[n] for n in res.names}
    if noise:
        cols = apply_to_columns(cols, sensor_profile("production", seed=index))
    cols |= derived_columns(cols, cal, names, qc)
    if any(n in PREVIEW_INPUTS for n in names):
        cols |= teacher_preview(cols, index, cal, preview_noise)
    keep = cols["time"] >= DROP_FIRST_S - 1e-9
    return {n: np.asarray(cols[n])[keep] for n in ("time", *names, *VIRTUAL_SENSOR_TARGETS)}


VAL_FRACTION = 0.1


def split_by_scenario(scenario: np.ndarray, seed: int) -> np.ndarray:
    """True for the rows of the validation scenarios (a tenth, drawn with ``seed``)."""
    ids = np.unique(scenario)
    rng = np.random.default_rng(seed)
    val_ids = rng.choice(ids, size=max(1, round(VAL_FRACTION * ids.size)), replace=False)
    return np.isin(scenario, val_ids)


TEACHER_NOISE_MPS = 0.08
TEACHER_NOISE_POLE = 0.9
"""The training preview is the true front velocity plus coloured noise (AR(1), pole 0.9: a 0.1 s memory)
of about the size of the sensor's own front error (0.07-0.10 m/s RMS). Why: in the ECU the preview is
the model's own estimate; trained on the bare truth it trusts the value too much (400 scenarios: R^2
0.811 / 0.788 on the thesis / held-out set with its own estimates fed back), with this noise it learns
to weigh it (0.812 / 0.811); retraining on its own fed-back estimates instead gave 0.802 / 0.803."""


PREVIEW_NOISES = ("fixed", "scaled")
"""``fixed``: the preview's training noise is TEACHER_NOISE_MPS on every scenario. ``scaled``: it is the
fitted error of the estimate the ECU feeds back, ``sqrt((SCALED_NOISE_GAIN v)^2 + SCALED_NOISE_FLOOR_MPS^2)``
for a front wheel moving ``v`` m/s RMS in that scenario. Why: on a smooth road the fed-back estimate errs
by far less than 0.08 m/s, and a network taught that the preview is that noisy there learns to ignore it
(600 scenarios: 4-8 % less error on smooth roads, the evaluation sets unchanged; docs/virtual-sensor.md)."""
SCALED_NOISE_GAIN = 0.4
SCALED_NOISE_FLOOR_MPS = 0.012


def preview_noise_mps(front: np.ndarray, time: np.ndarray, how: str = "fixed") -> np.ndarray:
    """The preview's training noise [m/s RMS] per front wheel (columns of ``front``, true velocities [m/s])."""
    if how not in PREVIEW_NOISES:
        raise ValueError(f"unknown preview noise '{how}': use one of {', '.join(PREVIEW_NOISES)}")
    if how == "fixed":
        return np.full(front.shape[1], TEACHER_NOISE_MPS)
    kept = front[time >= DROP_FIRST_S - 1e-9]
    moving = np.array([rms(kept[:, j]) for j in range(front.shape[1])])
    return np.hypot(SCALED_NOISE_GAIN * moving, SCALED_NOISE_FLOOR_MPS)


def teacher_preview(cols: dict[str, np.ndarray], seed: int, cal: EcuCalibration,
                    how: str = "fixed") -> dict[str, np.ndarray]:
    """The training values of the wheelbase preview: the true front velocities one wheelbase back, plus noise."""
    from scipy.signal import lfilter

    front = np.column_stack([cols["zu_dot_fl"], cols["zu_dot_fr"]])
    rng = np.random.default_rng([seed, 7])
    if how == "fixed":  # as every sensor shipped so far was trained, draw for draw
        white = rng.normal(0.0, TEACHER_NOISE_MPS * np.sqrt(1 - TEACHER_NOISE_POLE ** 2), front.shape)
    else:
        level = preview_noise_mps(front, np.asarray(cols["time"]), how)
        white = rng.normal(0.0, 1.0, front.shape) * (level * np.sqrt(1 - TEACHER_NOISE_POLE ** 2))
    noisy = front + lfilter([1.0], [1.0, -TEACHER_NOISE_POLE], white, axis=0)
    pv = preview_columns(noisy, np.asarray(cols[SPEED_INPUT], dtype=np.float64), cal)
    return {n: pv[:, i] for i, n in enumerate(PREVIEW_INPUTS)}


def finished_scenarios(root: Path) -> list[dict]:
    """The manifest entries of the corpus's finished scenarios (their file written), in order."""
    try:
        manifest = json.loads((root / "manifest.json").read_text())
    except FileNotFoundError:
        raise CorpusDataError(f"{root}: not a corpus folder (manifest.json missing); make one with "
                              "'rig corpus --out DIR --scenarios N'") from None
    except json.JSONDecodeError:
        raise CorpusDataError(f"{root}/manifest.json: broken JSON; rebuild the corpus") from None
    return [s for s in manifest.get("scenarios", []) if s.get("file") and (root / s["file"]).is_file()]


EXACT_SEED = 700_000
"""Seeds of the draw that picks a scenario for exact signals (:func:`exact_scenario`), apart from the noise's."""


def exact_scenario(index: int, share: float) -> bool:
    """Whether corpus scenario ``index`` keeps exact sensor signals when a share ``share`` of them does: a draw
    of its own per scenario, so the choice does not depend on which other scenarios are loaded."""
    return share > 0.0 and bool(np.random.default_rng(EXACT_SEED + index).random() < share)


def load_corpus(corpus_dir: str | Path, names: Sequence[str], noise: bool = True, limit: int | None = None,
                progress: Callable[[int, int], None] | None = None, preview_noise: str = "fixed",
                exact_share: float = 0.0, filter_accel_std_mps2: float | None = None) -> CorpusData:
    """Every finished, non-excluded scenario of the corpus (the first ``limit`` of them if given).

    ``exact_share`` (0..1, with ``noise``): that share of the scenarios, drawn per scenario, keeps exact
    signals, so the network also sees what a small signal looks like without the sensors' errors
    (docs/virtual-sensor.md: the trade against robustness to those errors). ``filter_accel_std_mps2``: the
    corner-acceleration noise [m/s^2] the derived-input filters assume (default: the ECU's filter's).
    """
    if not 0.0 <= exact_share <= 1.0:
        raise CorpusDataError(f"exact share {exact_share:g}: give a share from 0 to 1")
    qc = QuarterCarCalibration()
    if filter_accel_std_mps2 is not None:
        if not (np.isfinite(filter_accel_std_mps2) and filter_accel_std_mps2 > 0.0):
            raise CorpusDataError(f"filter acceleration noise {filter_accel_std_mps2:g} m/s^2: give a positive value")
        qc = replace(qc, accel_std_mps2=float(filter_accel_std_mps2))
    root = Path(corpus_dir)
    done = finished_scenarios(root)
    if limit is not None:
        done = done[:limit]
    if not done:
        raise CorpusDataError(f"{root}: the corpus has no finished scenario; run 'rig corpus' on it")
    banned = evaluation_roads()
    parts, kept, excluded = [], [], []
    for k, s in enumerate(done):
        spec = s["spec"]
        if road_realisation(spec["road"]) in banned:
            excluded.append(spec["road"])
            continue
        noisy = noise and not exact_scenario(int(s["index"]), exact_share)
        cols = scenario_columns(root / s["file"], int(s["index"]), noisy, names, preview_noise=preview_noise, qc=qc)
        cols["scenario"] = np.full(cols["time"].size, int(s["index"]), dtype=np.int64)
        parts.append(cols)
        kept.append({"index": int(s["index"]), "road": spec["road"], "speed_kmh": float(spec["speed_kmh"]),
                     "policy": spec["policy"], "law": spec.get("law", ""), "payload_kg": spec["payload_kg"],
                     "tyre_stiffness_factor": spec["tyre_stiffness_factor"], "exact_signals": not noisy})
        if progress:
            progress(k + 1, len(done))
    if not parts:
        raise CorpusDataError(f"{root}: every scenario is on a road of an evaluation set; nothing left to train on")
    columns = {n: np.concatenate([p[n] for p in parts]) for n in parts[0]}
    return CorpusData(columns, kept, excluded, noise, preview_noise, exact_share if noise else 0.0, qc.accel_std_mps2)
