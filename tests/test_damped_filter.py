"""The quarter-car filter scheduled on the commanded damping (ecu/damped_quarter_car_filter.py).

What it is for: under a soft law the passive filter believes in the wrong damping. So it is checked
against the plant's truth with the damper held soft, against the passive filter where the damper is
at its passive-equivalent current, and the ECU's cycle-by-cycle path against the training path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ecu.damped_quarter_car_filter import DampedQuarterCarFilter
from ecu.derived_inputs import COMMAND_INPUTS, KF_DAMPED_INPUTS, KF_INPUTS, DerivedInputs, derived_columns
from ecu.quarter_car_filter import QuarterCarFilter
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.sim_result import SimResult
from plant.simulator import Simulator
from tests.ecu_loop import ecu_against_offline, tiny_residual_model

CORNERS = ("fl", "fr", "rl", "rr")


def _drive(current_a: np.ndarray | float, road: str = "fatigue", speed_kmh: float = 20.0,
           duration_s: float = 12.0) -> dict[str, np.ndarray]:
    """A plant run with the dampers at the given currents (n, 4) or one current throughout."""
    sim = Simulator(make_road(road, length_m=road_length_for(speed_kmh, duration_s)),
                    Scenario(speed_kmh=speed_kmh, duration_s=duration_s, damper_mode="semi-active"))
    n = round(duration_s * sim.config.output_rate_hz)
    cmd = np.broadcast_to(np.asarray(current_a, dtype=np.float64), (n, 4)) if np.ndim(current_a) < 2 else current_a
    rows = np.array([sim.step(np.array(c)) for c in cmd])
    res = SimResult.from_rows(rows, sim.config.dt_output_s, sim.describe())
    return {n: np.asarray(res[n]) for n in res.names} | {c: cmd[:, i] for i, c in enumerate(COMMAND_INPUTS)}


def _r2(truth: np.ndarray, est: np.ndarray) -> float:
    return float(1 - np.sum((truth - est) ** 2) / np.sum((truth - truth.mean()) ** 2))


def _cmd(cols: dict[str, np.ndarray]) -> np.ndarray:
    return np.column_stack([cols[c] for c in COMMAND_INPUTS])


def test_with_the_damper_held_soft_it_tracks_the_wheels_better_than_the_passive_filter() -> None:
    cols = _drive(0.3)  # the soft end: 1000 N s/m front against the passive filter's 2500
    keep = cols["time"] >= 2.0
    damped = DampedQuarterCarFilter().run(cols["accel_z"], cols["roll_rate"], cols["pitch_rate"], _cmd(cols))
    passive = QuarterCarFilter().run(cols["accel_z"], cols["roll_rate"], cols["pitch_rate"])
    for i, c in enumerate(CORNERS):
        truth = cols[f"zu_dot_{c}"][keep]
        r_damped, r_passive = _r2(truth, damped[keep, i]), _r2(truth, passive[keep, i])
        assert r_damped > r_passive + 0.05, (c, r_damped, r_passive)


def test_at_the_passive_equivalent_current_it_is_the_passive_filter_up_to_its_grid() -> None:
    cols = _drive(0.815, road="cleats")
    damped = DampedQuarterCarFilter().run(cols["accel_z"], cols["roll_rate"], cols["pitch_rate"], _cmd(cols))
    passive = QuarterCarFilter().run(cols["accel_z"], cols["roll_rate"], cols["pitch_rate"])
    rms = np.sqrt(np.mean(passive ** 2, axis=0))
    # the ECU's table gives 2431 N s/m at 0.815 A (the plant 2500) and the grid is 5 % apart: a few per cent
    assert np.all(np.sqrt(np.mean((damped - passive) ** 2, axis=0)) < 0.05 * rms)


def test_a_whole_run_equals_stepping_it_cycle_by_cycle_under_jumping_currents() -> None:
    rng = np.random.default_rng(7)
    n = 1500
    a, p, q = (np.cumsum(rng.normal(scale=s, size=n)) for s in (0.5, 0.01, 0.01))
    cmd = np.repeat(rng.uniform(0.3, 1.6, size=(n // 50, 4)), 50, axis=0)
    f = DampedQuarterCarFilter()
    stepped = np.array([f.step(float(x), float(y), float(z), c) for x, y, z, c in zip(a, p, q, cmd, strict=True)])
    whole = DampedQuarterCarFilter().run(a, p, q, cmd)
    assert np.abs(stepped).max() > 0.1
    np.testing.assert_allclose(whole, stepped, rtol=0, atol=1e-12 * np.abs(stepped).max())
    f.reset()
    np.testing.assert_array_equal(f.step(a[0], p[0], q[0], cmd[0]), whole[0])  # reset: from rest again


def test_the_grid_index_is_the_nearest_in_log_and_clipped() -> None:
    f = DampedQuarterCarFilter()
    g = f.grid_nspm
    np.testing.assert_array_equal(f.grid_index(g), np.arange(g.size))
    np.testing.assert_array_equal(f.grid_index(np.array([1.0, 1e6, g[3] * 1.01, g[3] * 0.99])), [0, g.size - 1, 3, 3])
    np.testing.assert_allclose(f.damper.coefficient_at(np.array([0.3, 0.3, 1.6, 1.6])), [1000, 1000, 7200, 7200])


def test_the_ecu_feeds_the_damped_filter_as_it_was_trained(tmp_path: Path) -> None:
    inputs = ("accel_z", "roll_rate", "pitch_rate", *COMMAND_INPUTS, *KF_INPUTS, *KF_DAMPED_INPUTS)
    path = tiny_residual_model(tmp_path / "tiny.onnx", inputs, seed=5)
    ecu, offline, _, applied, _ = ecu_against_offline(path)
    assert len({tuple(np.round(a, 6)) for a in applied}) > 10  # the law moved the currents
    ok = np.isfinite(offline).all(axis=1)
    assert ok.sum() == 299 and np.isfinite(ecu[ok]).all()
    np.testing.assert_allclose(ecu[ok], offline[ok], rtol=0, atol=1e-5)


def test_it_is_computed_only_for_a_model_that_reads_it() -> None:
    cols = {"accel_z": np.zeros(5), "roll_rate": np.zeros(5), "pitch_rate": np.zeros(5),
            **{f"wheel_speed_{c}": np.full(5, 10.0) for c in CORNERS}}
    assert KF_DAMPED_INPUTS[0] not in derived_columns(cols, names=KF_INPUTS)
    assert KF_DAMPED_INPUTS[0] in derived_columns(cols, names=KF_DAMPED_INPUTS)
    d = DerivedInputs(KF_DAMPED_INPUTS)
    got = d.update({"accel_z": None, "roll_rate": 0.0, "pitch_rate": 0.0}, np.full(4, 0.8))
    assert all(got[k] is None for k in KF_DAMPED_INPUTS)
