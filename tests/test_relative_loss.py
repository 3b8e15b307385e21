"""The relative loss: weights per corner and scenario, and a weighted fit that follows them."""

from __future__ import annotations

import numpy as np
import pytest

from rig.sensor.relative_loss import LOSSES, RelativeLoss


def test_weights_divide_by_each_corner_and_scenarios_own_rms() -> None:
    rng = np.random.default_rng(0)
    scenario = np.repeat([4, 9, 2], [300, 500, 200])  # not sorted, not contiguous ids
    scale = np.array([[0.5, 0.1], [0.2, 0.01], [1.0, 0.3]])  # RMS per scenario and corner [m/s]
    y = rng.normal(size=(1000, 2)) * np.repeat(scale, [300, 500, 200], axis=0)
    w = RelativeLoss(floor_mps=0.05, power=0.5).weights(y, scenario)
    assert w.shape == y.shape and w.dtype == np.float32 and w.mean() == pytest.approx(1.0, rel=1e-6)
    expected = np.empty_like(y)
    for sid in (4, 9, 2):
        rows = scenario == sid
        expected[rows] = 1.0 / np.maximum(y[rows].std(axis=0), 0.05)  # power 0.5: 1 / RMS about the mean
    np.testing.assert_allclose(w, expected / expected.mean(), rtol=1e-5)
    # the almost still corner (0.01 m/s) is scaled by the floor, not by its own RMS
    assert w[400, 1] == pytest.approx(w[0, 1] * np.std(y[:300, 1]) / 0.05, rel=1e-4)


def test_power_one_is_r2s_own_scaling() -> None:
    y = np.concatenate([np.full(10, 1.0), np.full(10, -1.0), np.full(10, 0.2), np.full(10, -0.2)])[:, None]
    scenario = np.repeat([0, 1], 20)
    w = RelativeLoss(floor_mps=0.01, power=1.0).weights(y, scenario)
    assert w[25, 0] / w[0, 0] == pytest.approx(25.0)  # variance 1 against 0.04


def test_bad_parameters_and_the_named_losses() -> None:
    with pytest.raises(ValueError, match="floor_mps > 0"):
        RelativeLoss(floor_mps=0.0)
    assert LOSSES["mse"] is None and isinstance(LOSSES["relative"], RelativeLoss)
    assert "0.05 m/s" in LOSSES["relative"].describe()


def test_a_weighted_fit_follows_the_rows_that_weigh_more() -> None:
    """Two groups of rows ask for different outputs at the same inputs: the plain loss settles between
    them, the weighted one near the group weighing nine times more."""
    pytest.importorskip("torch")
    from rig.sensor.train import TrainConfig, train_mlp

    rng = np.random.default_rng(1)
    x = rng.uniform(-1.0, 1.0, size=(4000, 1))
    y = np.where(np.arange(4000) < 2000, 0.0, 1.0)[:, None]
    w = np.where(np.arange(4000) < 2000, 9.0, 1.0)[:, None]
    cfg = TrainConfig(hidden=(8,), epochs=30, batch_size=256, learning_rate=0.01, lr_drop_every=10, threads=1)
    val = slice(None, None, 8)  # both groups, so the kept epoch is chosen on the same mixture
    plain = train_mlp(x, y, x[val], y[val], cfg).predict(x[:200]).mean()
    weighted = train_mlp(x, y, x[val], y[val], cfg, w_train=w, w_val=w[val]).predict(x[:200]).mean()
    assert 0.4 < plain < 0.6
    assert 0.05 < weighted < 0.15  # the weighted mean of the targets: 1/10
