"""A causal recurrent virtual sensor (GRU) whose state the ECU carries across cycles through the ONNX graph.

Why: a time-delay network sees a fixed 100 ms; the wheel's and the body's motions have memory
longer than that (the body's 1-1.5 Hz modes), and a longer window grows the input (and the cost)
linearly. A GRU keeps what it needs in a small state. In the ECU each cycle is one step: inputs
``features`` [1, F] and ``state_in`` [1, H], outputs ``zu_dot`` [1, 4] and ``state_out`` [1, H]
(ecu/virtual_sensor.py feeds the state back). Like the hybrid network it corrects the ECU's
quarter-car filter (the graph adds the filter's estimate back).

Training: truncated back-propagation through time on chunks of ``chunk`` cycles of each corpus
run, the state starting from zero and the first ``burn_in`` cycles of a chunk not scored (the ECU
also starts from zero); validation on held-back corpus scenarios, as the other corpus models.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from ecu.contract import VIRTUAL_SENSOR_TARGETS, input_units
from ecu.derived_inputs import KF_INPUTS, SPEED_INPUT, is_derived
from rig.sensor.corpus_data import load_corpus
from rig.sensor.corpus_train import CORPUS_INPUTS, CorpusModelSpec, corpus_metadata, split_by_scenario
from rig.sensor.export import OPSET, save_onnx
from rig.sensor.train import zscore_stats

GRU_INPUTS = (*CORPUS_INPUTS, *KF_INPUTS)


@dataclass(frozen=True)
class GruConfig:
    """Training of the recurrent sensor: ``chunk`` cycles per sequence, the first ``burn_in`` of them
    only warm the state (not scored), so the network learns from a state it built itself."""

    hidden: int = 64
    chunk: int = 200
    burn_in: int = 50
    epochs: int = 12
    batch_size: int = 64
    learning_rate: float = 0.003
    lr_drop_every: int = 4
    seed: int = 0
    threads: int = 2


@dataclass(frozen=True)
class GruWeights:
    """Normalisation, GRU (torch gate order r, z, n) and the linear head, as arrays."""

    mean: np.ndarray
    std: np.ndarray
    w_ih: np.ndarray
    w_hh: np.ndarray
    b_ih: np.ndarray
    b_hh: np.ndarray
    w_out: np.ndarray
    b_out: np.ndarray
    best_epoch: int
    val_rmse_mps: float


def _chunks(x: np.ndarray, y: np.ndarray, scen: np.ndarray, chunk: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Non-overlapping time chunks [n, chunk, F] that never cross runs; the run id of each."""
    xs, ys, ids = [], [], []
    for sid in np.unique(scen):
        idx = np.flatnonzero(scen == sid)
        n = idx.size // chunk
        if n == 0:
            continue
        cut = idx[: n * chunk]
        xs.append(x[cut].reshape(n, chunk, -1))
        ys.append(y[cut].reshape(n, chunk, -1))
        ids.append(np.full(n, sid))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(ids)


def train_gru(x: np.ndarray, y_res: np.ndarray, scen: np.ndarray, cfg: GruConfig,
              on_epoch: Callable[[int, float, float], None] | None = None) -> GruWeights:
    """Train on the residual targets ``y_res`` (truth minus the filter), best held-back-scenario epoch kept."""
    import torch
    from torch import nn

    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    val_rows = split_by_scenario(scen, cfg.seed)
    mean, std = zscore_stats(x[~val_rows])
    xc, yc, ids = _chunks(((x - mean) / std).astype(np.float32), y_res.astype(np.float32), scen, cfg.chunk)
    val = np.isin(ids, np.unique(scen[val_rows]))
    xt, yt = torch.from_numpy(xc[~val]), torch.from_numpy(yc[~val])
    xv, yv = torch.from_numpy(xc[val]), torch.from_numpy(yc[val])
    gru = nn.GRU(x.shape[1], cfg.hidden, batch_first=True)
    head = nn.Linear(cfg.hidden, y_res.shape[1])
    params = list(gru.parameters()) + list(head.parameters())
    opt = torch.optim.Adam(params, lr=cfg.learning_rate)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_drop_every, gamma=0.5)
    b = cfg.burn_in

    def loss_of(xb, yb):
        out, _ = gru(xb)
        return torch.mean((head(out)[:, b:] - yb[:, b:]) ** 2)

    best = (float("inf"), 0, None)
    for epoch in range(1, cfg.epochs + 1):
        perm = torch.from_numpy(rng.permutation(len(xt)))
        total = 0.0
        for start in range(0, len(xt), cfg.batch_size):
            idx = perm[start:start + cfg.batch_size]
            opt.zero_grad()
            loss = loss_of(xt[idx], yt[idx])
            loss.backward()
            nn.utils.clip_grad_norm_(params, 1.0)
            opt.step()
            total += float(loss.detach()) * len(idx)
        sched.step()
        with torch.no_grad():
            v = float(sum(float(loss_of(xv[i:i + 256], yv[i:i + 256])) * len(xv[i:i + 256])
                          for i in range(0, len(xv), 256)) / len(xv))
        if v < best[0]:
            best = (v, epoch, [p.detach().clone().numpy() for p in params])
        if on_epoch:
            on_epoch(epoch, total / len(xt), v)
    w_ih, w_hh, b_ih, b_hh, w_out, b_out = best[2]  # type: ignore[misc]
    return GruWeights(mean, std, w_ih, w_hh, b_ih, b_hh, w_out, b_out, best[1], float(np.sqrt(best[0])))


def _onnx_gates(w: np.ndarray, h: int) -> np.ndarray:
    """Torch's (r, z, n) gate blocks in ONNX's (z, r, h) order."""
    r, z, n = w[:h], w[h:2 * h], w[2 * h:]
    return np.concatenate([z, r, n])


def gru_to_onnx(w: GruWeights, inputs: tuple[str, ...], metadata: dict[str, str]) -> onnx.ModelProto:
    """One ECU cycle of the GRU: normalise, step the state, head, add the filter estimate."""
    h = w.w_hh.shape[1]
    f = w.mean.size
    f32 = np.float32
    inits = [numpy_helper.from_array(w.mean.astype(f32).reshape(1, f), "mean"),
             numpy_helper.from_array(w.std.astype(f32).reshape(1, f), "std"),
             numpy_helper.from_array(_onnx_gates(w.w_ih, h)[None].astype(f32), "W"),
             numpy_helper.from_array(_onnx_gates(w.w_hh, h)[None].astype(f32), "R"),
             numpy_helper.from_array(np.concatenate([_onnx_gates(w.b_ih, h), _onnx_gates(w.b_hh, h)])[None].astype(f32),
                                     "B"),
             numpy_helper.from_array(w.w_out.T.astype(f32), "Wo"), numpy_helper.from_array(w.b_out.astype(f32), "Bo"),
             numpy_helper.from_array(np.array([0], dtype=np.int64), "ax0"),
             numpy_helper.from_array(np.array([inputs.index(n) for n in KF_INPUTS], dtype=np.int64), "kf_idx")]
    nodes = [helper.make_node("Sub", ["features", "mean"], ["c"]), helper.make_node("Div", ["c", "std"], ["xn"]),
             helper.make_node("Unsqueeze", ["xn", "ax0"], ["x3"]),
             helper.make_node("Unsqueeze", ["state_in", "ax0"], ["h0"]),
             helper.make_node("GRU", ["x3", "W", "R", "B", "", "h0"], ["", "h1"], hidden_size=h, linear_before_reset=1),
             helper.make_node("Squeeze", ["h1", "ax0"], ["state_out"]),
             helper.make_node("MatMul", ["state_out", "Wo"], ["m"]), helper.make_node("Add", ["m", "Bo"], ["corr"]),
             helper.make_node("Gather", ["features", "kf_idx"], ["kf"], axis=1),
             helper.make_node("Add", ["corr", "kf"], ["zu_dot"])]
    graph = helper.make_graph(nodes, "virtual_sensor_gru",
                              [helper.make_tensor_value_info("features", TensorProto.FLOAT, [1, f]),
                               helper.make_tensor_value_info("state_in", TensorProto.FLOAT, [1, h])],
                              [helper.make_tensor_value_info("zu_dot", TensorProto.FLOAT, [1, 4]),
                               helper.make_tensor_value_info("state_out", TensorProto.FLOAT, [1, h])],
                              initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="suspension-vecu")
    model.ir_version = 8
    units = input_units([n for n in inputs if not is_derived(n)])
    helper.set_model_props(model, {"input_names": json.dumps(list(inputs)),
                                   "input_units": json.dumps([units.get(n, "") for n in inputs]),
                                   "output_names": json.dumps(list(VIRTUAL_SENSOR_TARGETS)),
                                   "architecture": json.dumps({"gru": h, "head": 4}), **metadata})
    onnx.checker.check_model(model)
    return model


def gru_reference(w: GruWeights, x: np.ndarray, kf: np.ndarray) -> np.ndarray:
    """The exported step in numpy (float64), from a zero state over a time-ordered run: the export's check."""
    h = w.w_hh.shape[1]
    s = np.zeros(h)
    out = np.empty((len(x), 4))
    sig = lambda v: 1.0 / (1.0 + np.exp(-v))  # noqa: E731
    for k, row in enumerate((x - w.mean) / w.std):
        gi, gh = w.w_ih @ row + w.b_ih, w.w_hh @ s + w.b_hh
        r, z = sig(gi[:h] + gh[:h]), sig(gi[h:2 * h] + gh[h:2 * h])
        n = np.tanh(gi[2 * h:] + r * gh[2 * h:])
        s = (1 - z) * n + z * s
        out[k] = w.w_out @ s + w.b_out + kf[k]
    return out


def train_gru_model(corpus_dir: str | Path, out_dir: str | Path, cfg: GruConfig | None = None, noise: bool = True,
                    limit: int | None = None, on_epoch: Callable[[int, float, float], None] | None = None,
                    progress: Callable[[str], None] | None = None) -> tuple[Path, GruWeights, int]:
    """Load the corpus, train the GRU, write ``OUT/gru.onnx``; returns the path, the weights, the scenario count."""
    cfg = cfg or GruConfig()
    data = load_corpus(corpus_dir, (*GRU_INPUTS, SPEED_INPUT), noise=noise, limit=limit)
    if progress:
        progress(f"{len(data.scenarios)} scenarios, {data.columns['time'].size} rows")
    cols = data.columns
    x = np.column_stack([cols[n] for n in GRU_INPUTS])
    kf = np.column_stack([cols[n] for n in KF_INPUTS])
    y = np.column_stack([cols[t] for t in VIRTUAL_SENSOR_TARGETS])
    w = train_gru(x, y - kf, cols["scenario"], cfg, on_epoch)
    spec = CorpusModelSpec("gru", 1, GRU_INPUTS, residual=True, hidden=(cfg.hidden,))
    meta = {**corpus_metadata(data, spec, w.val_rmse_mps, w.best_epoch), "state_size": str(cfg.hidden)}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return save_onnx(gru_to_onnx(w, GRU_INPUTS, meta), out / "gru.onnx"), w, len(data.scenarios)
