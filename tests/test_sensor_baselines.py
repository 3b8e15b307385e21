"""The virtual-sensor baselines are honest: the Kalman filter is causal, and the input-free predictor
shows how much of the random split is leak."""

from __future__ import annotations

import numpy as np

from rig.sensor import kalman
from rig.sensor.baselines import interpolation_estimate
from rig.sensor.dataset import DatasetSpec, build_dataset


def _run(n: int = 400) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(3)
    t = np.arange(n) * kalman.DT_S
    data = {"time": t, "scenario": np.zeros(n, dtype=np.int64),
            "split": np.where(np.arange(n) % 5 == 2, "test", "train").astype(str)}
    for name in ("accel_z", "roll_rate", "pitch_rate"):
        data[name] = rng.normal(0.0, 1.0, n)
    for i, c in enumerate(("fl", "fr", "rl", "rr")):
        data[f"zu_dot_{c}"] = 0.1 * (i + 1) * t  # a linear target: interpolation is exact
    return data


def test_the_kalman_filter_reads_no_future_sample():
    data = _run()
    before = kalman.estimate(data, 0.1)
    k = 200
    for name in ("accel_z", "roll_rate", "pitch_rate"):
        data[name][k + 1:] += 5.0  # change the future only
    after = kalman.estimate(data, 0.1)
    np.testing.assert_array_equal(after[: k + 1], before[: k + 1])
    assert not np.array_equal(after[k + 1:], before[k + 1:])
    np.testing.assert_array_equal(kalman.backward_rate(np.array([1.0, 3.0, 2.0]), 0.5), [0.0, 4.0, -2.0])


def test_model_error_changes_the_filter_and_zero_error_is_the_true_model():
    data = _run()
    np.testing.assert_array_equal(kalman.estimate(data, 0.1, model_error=0.0), kalman.estimate(data, 0.1))
    assert not np.allclose(kalman.estimate(data, 0.1, model_error=0.1), kalman.estimate(data, 0.1))


def test_interpolation_predictor_uses_only_training_targets():
    data = _run()
    est = interpolation_estimate(data)
    test = data["split"] == "test"
    np.testing.assert_allclose(est[test, 2], data["zu_dot_rl"][test], atol=1e-12)  # linear: exact
    data["zu_dot_rl"][test] = 99.0  # the rows it predicts never feed it
    np.testing.assert_allclose(interpolation_estimate(data)[test, 2], est[test, 2])


def test_on_the_thesis_random_split_the_input_free_predictor_scores_high():
    """The leak the review measured: R^2 about 0.81 with no input at all."""
    from rig.sensor.baselines import interpolation_rows

    r2 = np.mean([r.r2 for r in interpolation_rows(build_dataset(DatasetSpec()))])
    assert 0.75 < r2 < 0.87
