"""Training of the thesis's virtual-sensor network (Table 2.3) with torch, on the CPU.

One fully connected network per corner: z-score input, FC 256, ReLU, FC 128,
ReLU, FC 1, mean-squared-error regression. Adam with initial learning rate
0.002, halved every 25 epochs, L2 regularisation 1e-7 (as weight decay), 100
epochs, seeded; the epoch with the lowest validation loss is kept. The thesis's
text describes 512-256-128-1 while its table says 256-128-1: ``hidden`` makes
both available.

Torch is imported only here (the ``train`` extra); the trained weights leave
this module as plain numpy arrays, and :mod:`rig.sensor.export` turns them into ONNX.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from rig.sensor.lazy_windows import LazyWindows


@dataclass(frozen=True)
class TrainConfig:
    """Hyper-parameters (defaults: thesis Table 2.3 and section 2.2)."""

    hidden: tuple[int, ...] = (256, 128)
    epochs: int = 100
    learning_rate: float = 0.002
    lr_drop_every: int = 25
    lr_drop_factor: float = 0.5
    l2: float = 1e-7
    batch_size: int = 128
    """MATLAB's default mini-batch size (the thesis trained in MATLAB)."""
    seed: int = 0
    threads: int = 2


@dataclass(frozen=True)
class MlpWeights:
    """A trained network as arrays: normalisation, then (W, b) per layer with ReLU between."""

    mean: np.ndarray
    std: np.ndarray
    layers: tuple[tuple[np.ndarray, np.ndarray], ...]
    history: dict[str, list[float]] = field(default_factory=dict)
    best_epoch: int = 0

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Forward pass in numpy (float64): the reference the ONNX export is checked against."""
        h = (np.asarray(x, dtype=np.float64) - self.mean) / self.std
        for i, (w, b) in enumerate(self.layers):
            h = h @ w + b
            if i < len(self.layers) - 1:
                h = np.maximum(h, 0.0)
        return h


def zscore_stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation per feature; a constant feature gets std 1 (it carries nothing)."""
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    return mean, np.where(std > 1e-12, std, 1.0)


def _normalised_tensor(x: np.ndarray, mean: np.ndarray, std: np.ndarray, consume: bool):
    """``(x - mean) / std`` as a float32 tensor; with ``consume`` and a float32 ``x``, computed in x's own memory
    and shared with the tensor (the same numbers: float32 arithmetic either way), so a corpus of several GB is
    not held three times over."""
    import torch

    if consume and x.dtype == np.float32 and x.flags.writeable and x.flags.c_contiguous:
        np.subtract(x, mean, out=x)
        np.divide(x, std, out=x)
        return torch.from_numpy(x)
    return torch.tensor((x - mean) / std, dtype=torch.float32)


def train_mlp(x_train: np.ndarray | LazyWindows, y_train: np.ndarray, x_val: np.ndarray | LazyWindows,
              y_val: np.ndarray,
              cfg: TrainConfig | None = None, on_epoch: Callable[[int, float, float], None] | None = None,
              consume: bool = False, w_train: np.ndarray | None = None,
              w_val: np.ndarray | None = None) -> MlpWeights:
    """Train one network (outputs = y's columns) and return the best-validation weights.

    ``w_train``, ``w_val``: optional loss weights of y's shape (a weighted mean squared error, training and the
    choice of the best epoch alike); without them every output of every row counts the same.

    ``x_train`` and ``x_val`` may be :class:`LazyWindows`: the training windows are then gathered and
    normalised batch by batch (the validation windows once), never held as one matrix.

    ``consume``: the caller gives ``x_train`` away (a float32 array is normalised in place, its values are then
    z-scores); the weights are the same either way.
    """
    import torch
    from torch import nn

    cfg = cfg or TrainConfig()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    lazy = isinstance(x_train, LazyWindows)
    mean, std = x_train.zscore_stats() if lazy else zscore_stats(x_train)
    if isinstance(x_val, LazyWindows):
        x_val = x_val.materialise()
    y_train = y_train.reshape(len(y_train), -1)
    y_val = y_val.reshape(len(y_val), -1)
    if lazy:
        mean_t, std_t = (torch.tensor(v, dtype=torch.float32) for v in (mean, std))
        xt = None
    else:
        xt = _normalised_tensor(x_train, mean, std, consume)
    yt = torch.tensor(y_train, dtype=torch.float32)
    xv = torch.tensor((x_val - mean) / std, dtype=torch.float32)
    yv = torch.tensor(y_val, dtype=torch.float32)
    wt = None if w_train is None else torch.tensor(np.reshape(w_train, y_train.shape), dtype=torch.float32)
    wv = None if w_val is None else torch.tensor(np.reshape(w_val, y_val.shape), dtype=torch.float32)
    sizes: Sequence[int] = (int(mean.size), *cfg.hidden, y_train.shape[1])
    mods: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        mods.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            mods.append(nn.ReLU())
    net = nn.Sequential(*mods)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate, weight_decay=cfg.l2)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=cfg.lr_drop_every, gamma=cfg.lr_drop_factor)
    mse = nn.MSELoss()

    def loss_fn(pred, y, w=None):
        return mse(pred, y) if w is None else (w * (pred - y) ** 2).mean()
    best = (float("inf"), 0, None)
    history: dict[str, list[float]] = {"train_loss": [], "val_loss": []}
    n = len(x_train)

    def batch(idx):
        if xt is not None:
            return xt[idx]
        return (torch.from_numpy(x_train.take(idx.numpy())) - mean_t) / std_t

    for epoch in range(1, cfg.epochs + 1):
        net.train()
        perm = torch.from_numpy(rng.permutation(n))
        total = 0.0
        for start in range(0, n, cfg.batch_size):
            idx = perm[start:start + cfg.batch_size]
            opt.zero_grad()
            loss = loss_fn(net(batch(idx)), yt[idx], None if wt is None else wt[idx])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        sched.step()
        net.eval()
        with torch.no_grad():
            val = float(loss_fn(net(xv), yv, wv))
        history["train_loss"].append(total / n)
        history["val_loss"].append(val)
        if val < best[0]:
            best = (val, epoch, [p.detach().clone() for p in net.parameters()])
        if on_epoch:
            on_epoch(epoch, total / n, val)
    params = best[2]
    assert params is not None
    layers = tuple((params[i].numpy().T.astype(np.float64), params[i + 1].numpy().astype(np.float64))
                   for i in range(0, len(params), 2))
    return MlpWeights(mean, std, layers, history, best[1])


def torch_predict(weights: MlpWeights, x: np.ndarray) -> np.ndarray:
    """The trained network's float32 torch forward pass (what the ONNX export must reproduce)."""
    import torch

    h = torch.tensor((np.asarray(x) - weights.mean) / weights.std, dtype=torch.float32)
    with torch.no_grad():
        for i, (w, b) in enumerate(weights.layers):
            h = h @ torch.tensor(w, dtype=torch.float32) + torch.tensor(b, dtype=torch.float32)
            if i < len(weights.layers) - 1:
                h = torch.relu(h)
    return h.numpy().astype(np.float64)
