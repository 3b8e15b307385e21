"""``rig train --corpus DIR --model NAME``: a virtual sensor trained on the corpus, exported for the ECU.

Families (all one ONNX file, four outputs, normalisation and metadata inside):

* ``tdnn-12``: the time-delay network on the 12 thesis signals only (what the corpus alone buys);
* ``mlp-c``: the thesis MLP on one sample of the corpus inputs (the baseline);
* ``tdnn-c``: a time-delay network over the last 10 samples (100 ms) of the 12 thesis signals, the
  longitudinal and lateral accelerations and the ECU's own last commanded currents;
* ``hybrid``: the same window plus the ECU's quarter-car Kalman filter estimates; the network
  learns the filter's error and the graph adds the filter's latest estimate back, so where the
  network knows nothing it falls back towards physics instead of towards its training mean;
* ``hybrid-preview``: ``hybrid`` plus its own front estimates one wheelbase ago
  (ecu/wheelbase_preview.py), which make the warp mode that no body IMU sees observable; trained with
  the relative loss (rig/sensor/relative_loss.py), so quiet roads count as the R^2 metric counts them;
* ``hybrid-ripple``: ``hybrid-preview`` plus each wheel's speed ripple (its speed over the four's mean,
  less 1: ecu/derived_inputs.py), which carries the wheel's own vertical motion (its rolling radius and
  the road's slope under it) where the body's IMU sees none of a warp pattern;
* ``hybrid-damped``: ``hybrid-preview`` plus the quarter-car filter scheduled on the damping the ECU
  commanded (ecu/damped_quarter_car_filter.py), meant for the soft damping a comfort law runs with
  (measured and not kept: docs/virtual-sensor.md).

Validation is by scenario (a tenth of the corpus scenarios, never rows of a training run), so the
kept epoch is the one that generalises to new roads, not the one that remembers the training roads.
The metadata carry the training scenarios (provenance: in-sample marking) and the training
domain (speed range, per-input 0.1 % and 99.9 % quantiles, the damper policies seen, the
agreement limit measured on the validation scenarios: rig/sensor/guard_limit.py) for the ECU's
out-of-domain guard.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from common.stats import rms
from ecu.contract import VIRTUAL_SENSOR_INPUTS, VIRTUAL_SENSOR_TARGETS
from ecu.derived_inputs import (
    COMMAND_INPUTS,
    FILTER_ACCEL_STD_KEY,
    KF_DAMPED_INPUTS,
    KF_INPUTS,
    RIPPLE_INPUTS,
    SPEED_INPUT,
    is_derived,
)
from ecu.wheelbase_preview import PREVIEW_INPUTS
from rig.sensor.corpus_data import CorpusData, load_corpus, split_by_scenario
from rig.sensor.export import mlp_to_onnx, save_onnx
from rig.sensor.lazy_windows import LazyWindows, window_ends
from rig.sensor.provenance import metadata_entries
from rig.sensor.relative_loss import LOSSES
from rig.sensor.train import MlpWeights, TrainConfig, train_mlp

CORPUS_INPUTS = (*VIRTUAL_SENSOR_INPUTS, "accel_x", "accel_y", *COMMAND_INPUTS)


@dataclass(frozen=True)
class CorpusModelSpec:
    name: str
    window: int
    inputs: tuple[str, ...]
    residual: bool = False
    hidden: tuple[int, ...] = (256, 128)
    loss: str = "mse"
    """A name of rig/sensor/relative_loss.py's LOSSES."""
    preview_noise: str = "fixed"
    """How the wheelbase preview's training noise is sized (corpus_data.PREVIEW_NOISES); only a family with
    the preview inputs has any."""


CORPUS_MODELS = {
    "tdnn-12": CorpusModelSpec("tdnn-12", 10, VIRTUAL_SENSOR_INPUTS),  # the ablation: the corpus, the thesis inputs
    "mlp-c": CorpusModelSpec("mlp-c", 1, CORPUS_INPUTS),
    "tdnn-c": CorpusModelSpec("tdnn-c", 10, CORPUS_INPUTS),
    "hybrid": CorpusModelSpec("hybrid", 10, (*CORPUS_INPUTS, *KF_INPUTS), residual=True),
    "hybrid-preview": CorpusModelSpec("hybrid-preview", 10, (*CORPUS_INPUTS, *KF_INPUTS, *PREVIEW_INPUTS),
                                      residual=True, loss="relative", preview_noise="scaled"),
    "hybrid-ripple": CorpusModelSpec("hybrid-ripple", 10, (*CORPUS_INPUTS, *KF_INPUTS, *PREVIEW_INPUTS, *RIPPLE_INPUTS),
                                     residual=True, loss="relative", preview_noise="scaled"),
    "hybrid-damped": CorpusModelSpec("hybrid-damped", 10,
                                     (*CORPUS_INPUTS, *KF_INPUTS, *KF_DAMPED_INPUTS, *PREVIEW_INPUTS),
                                     residual=True, loss="relative", preview_noise="scaled"),
}
CORPUS_TRAIN = TrainConfig(epochs=16, batch_size=1024, learning_rate=0.003, lr_drop_every=3, lr_drop_factor=0.5)
"""Fewer, larger batches than the thesis's 100 epochs of 128: the corpus has ~50 times its rows."""


@dataclass(frozen=True)
class TrainedCorpusModel:
    path: Path
    spec: CorpusModelSpec
    val_rmse_mps: float
    best_epoch: int
    n_train_rows: int
    n_scenarios: int
    stride: int = 1
    """Every stride-th window of each scenario was trained on."""


def _residual_columns(spec: CorpusModelSpec) -> list[int] | None:
    """Indices, in the flattened window, of the latest sample's filter estimates (FL, FR, RL, RR)."""
    if not spec.residual:
        return None
    last = (spec.window - 1) * len(spec.inputs)
    return [last + spec.inputs.index(n) for n in KF_INPUTS]


def training_domain(data: CorpusData, spec: CorpusModelSpec) -> dict:
    """What the model was trained on, for the ECU's out-of-domain guard."""
    cols = data.columns
    q = {n: [float(np.quantile(cols[n], 0.001)), float(np.quantile(cols[n], 0.999))]
         for n in spec.inputs if not is_derived(n)}
    speed = cols.get(SPEED_INPUT)  # quantiles, not min/max: a wheel locked or spun up in a few runs reads -100 m/s
    return {"speed_mps": [float(np.quantile(speed, 0.001)), float(np.quantile(speed, 0.999))] if speed is not None
            else None,
            "input_quantiles": q, "policies": sorted({s["policy"] for s in data.scenarios}),
            "noise_profile": "production" if data.noise else "none",
            **({"exact_share": data.exact_share} if data.exact_share else {})}


def train_corpus_model(corpus_dir: str | Path, name: str, out_dir: str | Path, cfg: TrainConfig | None = None,
                       noise: bool = True, limit: int | None = None, window: int | None = None,
                       hidden: tuple[int, ...] | None = None, loss: str | None = None, stride: int = 1,
                       preview_noise: str | None = None, exact_share: float = 0.0,
                       filter_accel_std_mps2: float | None = None,
                       on_epoch: Callable[[int, float, float], None] | None = None,
                       progress: Callable[[str], None] | None = None,
                       loading: Callable[[int, int], None] | None = None) -> TrainedCorpusModel:
    """Load the corpus (``loading(k, n)`` after each scenario), train model ``name`` (its history ``window``
    [cycles], ``hidden`` layer sizes and ``loss`` if given, else the family's) on every ``stride``-th window
    of each scenario, the preview's training noise sized as ``preview_noise`` says (corpus_data.PREVIEW_NOISES;
    else the family's), ``exact_share`` of the scenarios with exact signals and the derived-input filters assuming
    ``filter_accel_std_mps2`` of corner-acceleration noise (corpus_data.load_corpus), write ``OUT/<name>.onnx``."""
    spec = CORPUS_MODELS[name]
    if window is not None:
        spec = replace(spec, window=window)
    if hidden is not None:
        spec = replace(spec, hidden=tuple(hidden))
    if loss is not None:
        spec = replace(spec, loss=loss)
    if preview_noise is not None:
        spec = replace(spec, preview_noise=preview_noise)
    weighting = LOSSES[spec.loss]
    cfg = replace(cfg or CORPUS_TRAIN, hidden=spec.hidden)
    names = tuple(dict.fromkeys((*spec.inputs, SPEED_INPUT)))
    data = load_corpus(corpus_dir, names, noise=noise, limit=limit, progress=loading,
                       preview_noise=spec.preview_noise, exact_share=exact_share,
                       filter_accel_std_mps2=filter_accel_std_mps2)
    if progress:
        progress(f"{len(data.scenarios)} scenarios, {data.columns['time'].size} rows"
                 f"{f', {len(data.excluded)} excluded (evaluation roads)' if data.excluded else ''}")
    cols = np.column_stack([data.columns[n] for n in spec.inputs]).astype(np.float32)
    ends = window_ends(data.columns["scenario"], spec.window, stride)
    windows = LazyWindows(cols, ends, spec.window)  # gathered per batch: the columns, not W copies of them
    y = np.column_stack([data.columns[t][ends] for t in VIRTUAL_SENSOR_TARGETS])
    res_idx = _residual_columns(spec)
    target = y - (windows.last([spec.inputs.index(n) for n in KF_INPUTS]) if spec.residual else 0.0)
    val = split_by_scenario(data.columns["scenario"][ends], cfg.seed)
    weights = (None, None)
    if weighting is not None:
        rw = weighting.weights(y, data.columns["scenario"][ends])
        weights = (rw[~val], rw[val])
        del rw  # the two slices are copies; the whole array need not live through the training
    x_val = windows.subset(val).materialise()  # a tenth of the rows, used every epoch
    w = train_mlp(windows.subset(~val), target[~val], x_val, target[val], cfg, on_epoch=on_epoch,
                  w_train=weights[0], w_val=weights[1])
    pred = predict_weights(w, x_val, res_idx)
    val_rmse = rms(pred - y[val])
    path = export_corpus_model(w, spec, data, Path(out_dir), val_rmse, stride, schedule=describe_schedule(cfg))
    from rig.sensor.guard_limit import limit_from_excess, validation_excess, write_limit

    val_ids = np.unique(data.columns["scenario"][ends][val]).tolist()
    if progress:
        progress(f"measuring the guard's agreement limit on the {len(val_ids)} validation scenarios (the ECU's loop)")
    limit = limit_from_excess(validation_excess(path, corpus_dir, val_ids))  # the guard's, in the ECU's loop order
    write_limit(path, limit)
    if progress:
        progress(f"guard agreement limit {limit:.3f} m/s (from the {len(val_ids)} validation scenarios)")
    return TrainedCorpusModel(path, spec, val_rmse, w.best_epoch, int((~val).sum()), len(data.scenarios), stride)


def predict_weights(w: MlpWeights, x: np.ndarray, residual_of: Sequence[int] | None) -> np.ndarray:
    out = w.predict(x)
    return out + x[:, list(residual_of)] if residual_of is not None else out


def describe_schedule(cfg: TrainConfig) -> str:
    """The optimiser's schedule in words, for the metadata and the card (a longer one is a training choice)."""
    return (f"Adam {cfg.learning_rate:g} x{cfg.lr_drop_factor:g} every {cfg.lr_drop_every} epochs, "
            f"{cfg.epochs} epochs, batch {cfg.batch_size}")


def corpus_metadata(data: CorpusData, spec: CorpusModelSpec, val_rmse: float, best_epoch: int,
                    stride: int = 1, schedule: str | None = None) -> dict[str, str]:
    """The ONNX metadata every corpus-trained family carries: provenance, domain, validation."""
    return {**metadata_entries(data.scenarios), "window": str(spec.window), "model": spec.name,
            "training_source": "corpus", "training_policies": json.dumps(sorted({s["policy"] for s in data.scenarios})),
            "training_domain": json.dumps(training_domain(data, spec)), "validation": "by scenario",
            "val_rmse_mps": f"{val_rmse:.6g}", "best_epoch": str(best_epoch),
            "training_stride": str(stride), **({"training_schedule": schedule} if schedule else {}),
            "cycle_s": f"{float(np.median(np.diff(data.columns['time'][:200]))):.6g}",
            "loss": "mse" if LOSSES[spec.loss] is None else LOSSES[spec.loss].describe(),
            "residual_of": json.dumps(list(KF_INPUTS)) if spec.residual else "[]",
            **({"training_preview_noise": data.preview_noise} if set(PREVIEW_INPUTS) & set(spec.inputs) else {}),
            **({FILTER_ACCEL_STD_KEY: repr(float(data.filter_accel_std_mps2))} if reads_quarter_car_filter(spec)
               else {})}


def reads_quarter_car_filter(spec: CorpusModelSpec) -> bool:
    """Whether the family reads a derived-input filter (the preview falls back to the filter's estimate): the
    families ``rig train --filter-accel-std`` applies to, whose metadata then names the filter."""
    return bool(set(spec.inputs) & {*KF_INPUTS, *KF_DAMPED_INPUTS, *PREVIEW_INPUTS})


def export_corpus_model(w: MlpWeights, spec: CorpusModelSpec, data: CorpusData, out: Path, val_rmse: float,
                        stride: int = 1, schedule: str | None = None) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    meta = corpus_metadata(data, spec, val_rmse, w.best_epoch, stride, schedule)
    model = mlp_to_onnx(w, spec.inputs, list(VIRTUAL_SENSOR_TARGETS), meta, residual_of=_residual_columns(spec))
    return save_onnx(model, out / f"{spec.name}.onnx")


def write_corpus_card(done: TrainedCorpusModel) -> Path:
    """MODEL_CARD.md beside the model: what it is, what it was trained on, its inputs and domain.

    The metrics on the evaluation sets are added by ``rig evaluate-sensor`` runs (their tables are
    pasted in by whoever ships a model): a card states only what was measured.
    """
    import onnx

    meta = {p.key: p.value for p in onnx.load(str(done.path)).metadata_props}
    spec = done.spec
    dom = json.loads(meta["training_domain"])
    exact = f" (a share of {dom['exact_share']:g} of the scenarios exact)" if dom.get("exact_share") else ""
    lines = [f"# Virtual sensor `{spec.name}`", "",
             f"One network, four outputs (zu_dot FL, FR, RL, RR [m/s]); hidden layers {list(spec.hidden)}, ReLU; "
             f"input: the last {spec.window} cycle(s) at 100 Hz of {', '.join(spec.inputs)}.",
             *(["The network learns the error of the ECU's quarter-car Kalman filter (`kf_zu_dot_*`); the graph adds "
                "the filter's latest estimate back."] if spec.residual else []), "",
             f"Trained on {done.n_scenarios} corpus scenarios ({done.n_train_rows} windows"
             f"{f', one in {done.stride} of each scenario' if done.stride > 1 else ''}; a tenth of the scenarios "
             f"held back for validation: RMSE {done.val_rmse_mps:.4f} m/s, epoch {done.best_epoch}); damper policies "
             f"{', '.join(dom['policies'])}; sensor errors: {dom['noise_profile']}{exact}; the thesis, tuning and "
             "held-out "
             "roads excluded by construction.",
             f"Loss: {meta.get('loss', 'mse')}.",
             *([f"Schedule: {meta['training_schedule']}."] if "training_schedule" in meta else []),
             *([f"Preview training noise: {meta['training_preview_noise']} (rig/sensor/corpus_data.py)."]
               if "training_preview_noise" in meta else []),
             *([f"Its quarter-car filter assumes {meta[FILTER_ACCEL_STD_KEY]} m/s^2 of noise on the corner "
                "acceleration (ecu/derived_inputs.py)."] if FILTER_ACCEL_STD_KEY in meta else []),
             f"Speed domain {dom['speed_mps'][0]:.1f}-{dom['speed_mps'][1]:.1f} m/s (from the wheel speeds).", ""]
    path = done.path.parent / "MODEL_CARD.md"
    path.write_text("\n".join(lines) + "\n")
    return path
