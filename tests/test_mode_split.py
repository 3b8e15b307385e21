"""The split of a sensor's error into the body's modes (rig/sensor/mode_split.py).

Synthetic errors of a known mode check the arithmetic exactly; the shipped sensor on the thesis set
(20 s drives, shorter than the documentation's 30 s) checks what the documentation concludes from the
tool: warp is the largest share on the angled road at 10 km/h, removing it lifts the set's mean, and
a true preview lifts the rear wheels more than the front ones.
"""

from __future__ import annotations

import time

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


def test_a_mode_the_road_hardly_excites_has_no_r2():
    left = np.sin(2 * np.pi * 1.1 * T)
    side = 0.005 * np.sin(2 * np.pi * 3.7 * T)  # the roll mode (2 x side) 0.007 m/s RMS: moving, but barely
    truth = 0.3 * np.column_stack([left, left, np.roll(left, 50), np.roll(left, 50)])
    truth += np.column_stack([side, -side, side, -side])
    s = split("almost symmetric", truth, truth + 0.01 * np.cos(T)[:, None])
    roll_rms = float(np.sqrt(np.mean((truth @ MODE_MATRIX.T)[:, 1] ** 2)))
    assert 0.0 < roll_rms < 0.02
    assert np.isnan(s.mode_r2[1]) and np.isnan(s.mode_r2[3])
    assert np.isfinite(s.mode_r2[0]) and np.isfinite(s.mode_r2[2])


def test_mismatched_arrays_are_refused():
    with pytest.raises(ValueError, match="same"):
        split("x", np.zeros((10, 4)), np.zeros((10, 3)))


@pytest.fixture(scope="module")
def thesis_rows():
    return split_set(SHIPPED_MODEL, "thesis", duration_s=20.0)


def test_the_shipped_sensor_on_the_thesis_set(thesis_rows):
    by = {r.scenario: r for r in thesis_rows}
    assert len(thesis_rows) == 12
    angled = by["angled@10"]
    assert angled.error_share[3] == max(angled.error_share) and angled.error_share[3] > 0.4
    assert np.isnan(by["cleats@20"].mode_r2[3])  # cleats span the lane: no warp to score
    before = np.mean([r.corner_r2 for r in thesis_rows])
    after = np.mean([r.corner_r2_without_warp for r in thesis_rows])
    assert after > before + 0.02
    text = table(thesis_rows)
    assert "Over the set (12 scenarios, 48 corners)" in text and "of the whole set's" in text
    assert "'-': the road does not excite that mode" in text


def test_the_true_preview_lifts_the_rear_wheels_most_and_is_refused_without_a_preview(thesis_rows, capsys):
    bound = split_set(SHIPPED_MODEL, "thesis", duration_s=20.0, true_preview=True)
    rear = lambda rows: np.mean([r.corner_r2[2:] for r in rows])  # noqa: E731
    front = lambda rows: np.mean([r.corner_r2[:2] for r in rows])  # noqa: E731
    assert rear(bound) - rear(thesis_rows) > 0.02
    assert rear(bound) - rear(thesis_rows) > 1.5 * (front(bound) - front(thesis_rows))
    hybrid = SHIPPED_MODEL.parent / "hybrid"
    t0 = time.perf_counter()
    assert main(["--model", str(hybrid), "--true-preview", "--duration", "15"]) == 2
    assert time.perf_counter() - t0 < 4.0  # refused before any drive is simulated
    assert "reads no wheelbase preview" in capsys.readouterr().err


def test_the_command_line(tmp_path, capsys):
    out = tmp_path / "modes.csv"
    assert main(["--set", "thesis", "--duration", "15", "--csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "| fatigue@10 |" in printed and "without the warp error" in printed and "with only the warp" in printed
    lines = out.read_text().splitlines()
    assert lines[0].startswith("scenario,error_share_heave") and len(lines) == 13
    for bad, says in ((["--model", str(tmp_path / "none.onnx")], "no such file"), (["--csv", str(tmp_path)], "folder")):
        with pytest.raises(SystemExit) as stop:
            main(bad)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and says in err
    assert main(["--duration", "5"]) == 2
    assert "too short" in capsys.readouterr().err
