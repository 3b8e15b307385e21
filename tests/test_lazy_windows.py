"""Windows gathered per batch (rig/sensor/lazy_windows.py) train the network the held matrix trains."""

from __future__ import annotations

import numpy as np
import pytest

from rig.sensor.lazy_windows import LazyWindows, window_ends
from rig.sensor.train import TrainConfig, zscore_stats


def _table(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lengths = (40, 3, 57, 25)  # one scenario shorter than the window: no window of its own
    scenario = np.concatenate([np.full(n, k, dtype=np.int64) for k, n in enumerate(lengths)])
    return np.cumsum(rng.normal(size=(scenario.size, 3)), axis=0).astype(np.float32), scenario


def test_windows_end_in_their_own_scenario_every_stride_th() -> None:
    _x, scenario = _table()
    ends = window_ends(scenario, 5)
    assert ends.size == 36 + 53 + 21 and ends[0] == 4 and not np.isin(np.arange(40, 43), ends).any()
    start = np.r_[0, np.flatnonzero(np.diff(scenario)) + 1]
    first_of = {s: start[s] for s in range(4)}
    assert all(e - 4 >= first_of[scenario[e]] for e in ends)  # never across a scenario's start
    np.testing.assert_array_equal(window_ends(scenario, 5, stride=4),
                                  np.concatenate([np.arange(4, 40, 4), np.arange(47, 100, 4), np.arange(104, 125, 4)]))
    with pytest.raises(ValueError, match="stride"):
        window_ends(scenario, 5, stride=0)


def test_rows_statistics_and_subsets_are_those_of_the_held_matrix() -> None:
    x, scenario = _table()
    lazy = LazyWindows(x, window_ends(scenario, 5), 5)
    held = lazy.materialise(chunk=7)
    assert held.shape == lazy.shape == (110, 15)
    e = lazy.ends[17]
    np.testing.assert_array_equal(held[17], x[e - 4:e + 1].reshape(-1))  # oldest first
    np.testing.assert_array_equal(lazy.take(np.array([17, 3, 17])), held[[17, 3, 17]])
    mean, std = lazy.zscore_stats()
    ref_mean, ref_std = zscore_stats(held.astype(np.float64))
    np.testing.assert_allclose(mean, ref_mean, rtol=1e-12)
    np.testing.assert_allclose(std, ref_std, rtol=1e-12)
    mask = lazy.ends % 3 == 0
    np.testing.assert_array_equal(lazy.subset(mask).materialise(), held[mask])
    np.testing.assert_array_equal(lazy.last([2, 0]), x[lazy.ends][:, [2, 0]])


def test_a_network_trained_on_gathered_windows_matches_one_trained_on_the_matrix() -> None:
    pytest.importorskip("torch")
    from rig.sensor.train import train_mlp

    x, scenario = _table(1)
    lazy = LazyWindows(x, window_ends(scenario, 5), 5)
    y = np.sin(lazy.last([0, 1])) + 0.1 * lazy.last([2, 2])
    val = scenario[lazy.ends] == 3
    cfg = TrainConfig(hidden=(16,), epochs=6, batch_size=16, learning_rate=0.01)
    a = train_mlp(lazy.subset(~val), y[~val], lazy.subset(val), y[val], cfg)
    b = train_mlp(lazy.subset(~val).materialise(), y[~val], lazy.subset(val).materialise(), y[val], cfg)
    assert a.history["val_loss"][0] > 1.5 * min(a.history["val_loss"])  # it learnt something
    np.testing.assert_allclose(a.history["val_loss"], b.history["val_loss"], rtol=1e-3)
    held = lazy.subset(val).materialise()
    np.testing.assert_allclose(a.predict(held), b.predict(held), atol=1e-3)
