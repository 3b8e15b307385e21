"""The split of a sensor's error into the body's modes (rig/sensor/mode_split.py).

Synthetic errors of a known mode check the arithmetic exactly; a real set run through the shipped
sensor checks the figures the documentation quotes come out of the tool (warp is the largest share
on the angled road at 10 km/h, and removing it lifts the set's mean).
"""

from __future__ import annotations

import numpy as np
import pytest

from ecu.virtual_sensor import SHIPPED_MODEL
from rig.sensor.mode_split import MODE_MATRIX, main, split, split_set, table

T = np.linspace(0.0, 10.0, 1001)


def _truth() -> np.ndarray:
    rng = np.random.default_rng(3)
    return rng.normal(0.0, 0.2, size=(T.size, 4))


def test_the_mode_matrix_is_orthonormal_and_its_own_inverse():
    assert np.allclose(MODE_MATRIX @ MODE_MATRIX.T, np.eye(4), atol=1e-15)
    assert np.allclose(MODE_MATRIX @ MODE_MATRIX, np.eye(4), atol=1e-15)


def test_a_pure_warp_error_is_all_warp_and_removing_it_leaves_a_perfect_estimate():
    truth = _truth()
    warp = 0.05 * np.sin(2 * np.pi * 1.3 * T)[:, None] * np.array([1.0, -1.0, -1.0, 1.0])
    s = split("x", truth, truth + warp)
    assert s.error_share == pytest.approx((0.0, 0.0, 0.0, 1.0), abs=1e-12)
    assert s.mode_r2[:3] == pytest.approx((1.0, 1.0, 1.0), abs=1e-12)
    assert s.corner_r2_without_warp == pytest.approx((1.0,) * 4, abs=1e-12)
    assert s.corner_r2_warp_only == pytest.approx(s.corner_r2, rel=1e-12)
    # the corners' R^2 is what the warp error costs each: 1 - mean(e^2) / var(y), e = +-warp
    expected = 1.0 - np.mean(warp[:, 0] ** 2) / np.var(truth, axis=0)
    assert s.corner_r2 == pytest.approx(tuple(expected), rel=1e-12)


def test_shares_add_up_and_the_warp_share_is_what_its_removal_saves():
    truth = _truth()
    err = np.random.default_rng(4).normal(0.0, 0.05, size=truth.shape)
    s = split("x", truth, truth + err)
    assert sum(s.error_share) == pytest.approx(1.0, abs=1e-12)
    warp_t = (err @ MODE_MATRIX.T)[:, 3]
    assert s.error_share[3] == pytest.approx(np.sum(warp_t**2) / np.sum(err**2), rel=1e-12)
    # the squared error left without warp, over the four corners, is the total times (1 - warp share)
    left = np.var(truth, axis=0) * (1.0 - np.array(s.corner_r2_without_warp))
    total = np.var(truth, axis=0) * (1.0 - np.array(s.corner_r2))
    assert left.sum() == pytest.approx(total.sum() * (1.0 - s.error_share[3]), rel=1e-9)


def test_a_heave_error_is_not_touched_by_removing_warp():
    truth = _truth()
    s = split("x", truth, truth + 0.03)
    assert s.error_share[0] == pytest.approx(1.0, abs=1e-12)
    assert s.corner_r2_without_warp == pytest.approx(s.corner_r2, rel=1e-12)
    assert s.corner_r2_warp_only == pytest.approx((1.0,) * 4, abs=1e-12)


def test_a_mode_the_road_does_not_excite_has_no_r2():
    left = np.sin(2 * np.pi * 1.1 * T)
    truth = 0.3 * np.column_stack([left, left, np.roll(left, 50), np.roll(left, 50)])  # alike left and right
    s = split("symmetric", truth, truth + 0.01 * np.cos(T)[:, None])
    assert np.isnan(s.mode_r2[1]) and np.isnan(s.mode_r2[3])
    assert np.isfinite(s.mode_r2[0]) and np.isfinite(s.mode_r2[2])


def test_mismatched_arrays_are_refused():
    with pytest.raises(ValueError, match="same"):
        split("x", np.zeros((10, 4)), np.zeros((10, 3)))


def test_the_shipped_sensor_on_the_thesis_set():
    rows = split_set(SHIPPED_MODEL, "thesis", duration_s=20.0)
    by = {r.scenario: r for r in rows}
    assert len(rows) == 12
    angled = by["angled@10"]
    assert angled.error_share[3] == max(angled.error_share) and angled.error_share[3] > 0.4
    assert np.isnan(by["cleats@20"].mode_r2[3])  # cleats span the lane: no warp to score
    before = np.mean([r.corner_r2 for r in rows])
    after = np.mean([r.corner_r2_without_warp for r in rows])
    assert after > before + 0.02
    assert "Over the set (12 scenarios)" in table(rows)


def test_the_command_line(tmp_path, capsys):
    out = tmp_path / "modes.csv"
    assert main(["--set", "thesis", "--duration", "15", "--csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| fatigue@10 |" in printed and "without the warp error" in printed and "with only the warp" in printed
    lines = out.read_text().splitlines()
    assert lines[0].startswith("scenario,error_share_heave") and len(lines) == 13
    with pytest.raises(SystemExit) as stop:
        main(["--model", str(tmp_path / "none.onnx")])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such file" in err
    assert main(["--duration", "5"]) == 2
    assert "too short" in capsys.readouterr().err


def test_the_true_preview_is_a_bound_on_the_rear_wheels_and_is_refused_without_a_preview(capsys):
    own = split_set(SHIPPED_MODEL, "thesis", duration_s=15.0)
    bound = split_set(SHIPPED_MODEL, "thesis", duration_s=15.0, true_preview=True)
    rear = lambda rows: np.mean([r.corner_r2[2:] for r in rows])  # noqa: E731
    front = lambda rows: np.mean([r.corner_r2[:2] for r in rows])  # noqa: E731
    assert rear(bound) > rear(own) + 0.02
    assert abs(front(bound) - front(own)) < 0.02  # the fronts read no preview of their own
    hybrid = SHIPPED_MODEL.parent / "hybrid"
    assert main(["--model", str(hybrid), "--true-preview", "--duration", "15"]) == 2
    assert "reads no wheelbase preview" in capsys.readouterr().err
