"""rig evaluate-comfort --sensor-errors: the ECU reads erroneous sensors, the references and the truth stay
exact, scenario k draws the sensor evaluation's own errors, and every row and the headline say which;
--law-bias-time reaches the ECU of every run with one."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from plant.roads.registry import make_road
from plant.scenario import Scenario
from rig.comfort.protocol import scenario_errors
from rig.comfort.runs import System, passive_equivalent, simulate
from rig.sensor.set_eval import variant_simulator

ROAD, SPEED = "iso8608-C:seed=202", 50.0


def test_scenario_k_draws_the_errors_of_the_sensor_evaluations_noise_variant() -> None:
    assert scenario_errors("exact", 3) is None
    sim = variant_simulator(make_road(ROAD, length_m=50.0), Scenario(speed_kmh=SPEED, duration_s=1.0), "noise", 3)
    assert scenario_errors("production", 3) == sim.sensor_errors
    assert scenario_errors("production", 3) != scenario_errors("production", 4)
    from rig.comfort.protocol import thesis_errors

    # the thesis path numbers a scenario as the thesis set does, whichever of them a command runs
    picked = thesis_errors([("cleats", 20.0), ("cleats", 30.0)], "production")
    assert picked[("cleats", 20.0)] == scenario_errors("production", 7)
    assert picked[("cleats", 30.0)] == scenario_errors("production", 12)
    assert thesis_errors([("cleats", 20.0)], "exact") == {("cleats", 20.0): None}


def test_the_ecu_reads_the_errors_and_the_references_do_not() -> None:
    from rig.comfort.tuned import SHIPPED_TUNED, load_tuned

    errors = scenario_errors("production", 1)
    pe = [simulate(passive_equivalent(), ROAD, SPEED, sensor_errors=e) for e in (None, errors)]
    assert np.array_equal(pe[0]["az_cog"], pe[1]["az_cog"])  # no ECU: nothing reads the sensors
    assert not np.allclose(pe[0]["accel_z"], pe[1]["accel_z"])  # though the sensor channels carry the errors
    params = load_tuned(SHIPPED_TUNED).params("skyhook-linear", "comfort")
    law = System("skyhook-linear", "skyhook-linear", params=params)
    exact, noisy, again = (simulate(law, ROAD, SPEED, sensor_errors=e) for e in (None, errors, errors))
    assert np.array_equal(noisy["az_cog"], again["az_cog"])  # seeded: the same errors, the same run
    assert not np.allclose(noisy["az_cog"], exact["az_cog"])
    oracle = [simulate(replace(law, oracle=True), ROAD, SPEED, sensor_errors=e) for e in (None, errors)]
    assert not np.allclose(oracle[0]["az_cog"], oracle[1]["az_cog"])  # its body velocity is the noisy IMU's
    # the errors are small: the comfort they cost is a few per cent, not a different car
    from common.stats import rms

    assert rms(noisy.window(10.0)["az_cog"]) == pytest.approx(rms(exact.window(10.0)["az_cog"]), rel=0.1)


def test_the_calibrations_dc_blocker_reaches_the_ecu_of_the_run() -> None:
    from ecu.calibration import EcuCalibration
    from rig.comfort.tuned import SHIPPED_TUNED, load_tuned

    params = load_tuned(SHIPPED_TUNED).params("skyhook-linear", "comfort")
    law = System("skyhook-linear", "skyhook-linear", params=params)
    errors = scenario_errors("production", 1)
    default, blocked = (simulate(law, ROAD, SPEED, sensor_errors=errors, cal=c)
                        for c in (None, replace(EcuCalibration(), law_bias_time_s=2.0)))
    assert not np.allclose(default["az_cog"], blocked["az_cog"])
    same = simulate(law, ROAD, SPEED, sensor_errors=errors, cal=replace(EcuCalibration(), law_bias_time_s=0.0))
    assert np.array_equal(same["az_cog"], default["az_cog"])  # 0: no blocker, the default ECU


def test_a_caller_of_the_evaluation_gets_every_option_at_its_default(tmp_path) -> None:
    """rig report runs the evaluation itself: its arguments come from the command's own parser."""
    import argparse

    from rig.cli.comfort import _cmd_evaluate, evaluate_arguments

    args = evaluate_arguments(out=str(tmp_path), road="cleats", speed=20.0, systems=["proposed"], quiet=True,
                              parser=argparse.ArgumentParser())
    assert args.sensor_errors == "exact" and args.law_bias_time == 0.0 and args.set == "thesis"
    assert _cmd_evaluate(args) == 0 and (tmp_path / "comfort.csv").exists()
    rows = (tmp_path / "comfort.csv").read_text().splitlines()
    assert len(rows) == 4 and "sensor_errors" in rows[0] and all(r.count(",exact,") == 1 for r in rows[1:])
