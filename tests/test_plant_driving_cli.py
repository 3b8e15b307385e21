"""Driving situations on the command line and in scenario files: manoeuvres, speed profiles, variants.

Runs in-process through ``plant.cli.main`` (the console's code path, minus the interpreter start);
bad values are one line on stderr and exit code 2, as in tests/test_bad_input.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant.cli import build_parser
from plant.cli_driving import speed_profile_from_args, steering_from_args, vehicle_from_args
from plant.scenario_file import load_scenario_file
from plant.sim_result import read_parquet
from plant.vehicle_params import G_MPS2, VehicleParams
from tests.test_bad_input import run_in_process


def plant(argv: list[str], capfd: pytest.CaptureFixture[str]) -> tuple[object, str]:
    return run_in_process("plant", argv, capfd)


def simulate(tmp_path: Path, capfd: pytest.CaptureFixture[str], *args: str):
    out = tmp_path / "run.parquet"
    code, err = plant(["simulate", "--out", str(out), "--quiet", *args], capfd)
    assert code == 0, err
    return read_parquet(out)


def test_simulate_lane_change_with_a_payload(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    res = simulate(tmp_path, capfd, "--road", "iso8608-C", "--speed", "40", "--duration", "12", "--steer",
                   "lane-change", "--path-start", "5", "--payload-kg", "300", "--tyre-stiffness-factor", "0.9")
    assert res.metadata["steering"] == "lane-change" and res.metadata["closed_loop_steering"] is True
    assert 3.3 < res["position_y"].max() < 3.7
    fz = sum(res[f"tyre_force_{c}"][0] for c in ("fl", "fr", "rl", "rr"))
    assert fz == pytest.approx((1963.3 + 300.0) * G_MPS2, rel=0.02)


def test_straight_keeps_the_lane_and_omitted_steering_stays_open_loop(tmp_path: Path,
                                                                     capfd: pytest.CaptureFixture[str]) -> None:
    common = ("--road", "fatigue", "--speed", "20", "--duration", "3")
    assert simulate(tmp_path, capfd, *common, "--steer", "straight").metadata["closed_loop_steering"] is True
    hands_off = simulate(tmp_path, capfd, *common)
    assert hands_off.metadata["closed_loop_steering"] is False and not np.any(hands_off["steer_wheel_angle"])


def test_speed_profiles_on_the_command_line(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    res = simulate(tmp_path, capfd, "--road", "cleats", "--speed", "20", "--duration", "10", "--speed-profile",
                   "accelerate", "--speed-to", "60", "--speed-rate", "3")
    assert res.metadata["speed_profile"] == "accelerate"  # and the road was sized for 60 km/h
    assert res["vehicle_speed"][-1] * 3.6 == pytest.approx(60.0, abs=0.2)  # 40 km/h at 3 m/s^2: 3.7 s after 2 s
    table = tmp_path / "speeds.csv"
    table.write_text("time_s,speed_kmh\n0,30\n2,30\n6,10\n")
    res = simulate(tmp_path, capfd, "--road", "parallel", "--speed", "30", "--duration", "8", "--speed-profile",
                   str(table))
    assert res.metadata["speed_profile"] == "speeds.csv"
    assert res["vehicle_speed"][-1] * 3.6 == pytest.approx(10.0, abs=0.2)


def test_scenario_file_takes_the_new_kinds(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "circle.toml"
    f.write_text('[scenario]\nroad = "iso8608-B"\nspeed_kmh = 30\nduration_s = 8\n[scenario.steering]\n'
                 'kind = "circle"\ncircle_radius_m = -30.0\npath_start_x_m = 10.0\n')
    spec = load_scenario_file(f)
    assert (spec.steering.kind, spec.steering.circle_radius_m, spec.steering.path_start_x_m) == ("circle", -30.0, 10.0)
    res = simulate(tmp_path, capfd, "--scenario", str(f))
    assert res["yaw_rate"][-1] < 0  # turning right
    for text, closed in (('steering = "straight"\n', True), ("", False),
                         ('[scenario.steering]\nkind = "straight"\nlane_keeping = false\n', False),
                         ('steering = "lane-change"\n', True)):
        f.write_text('[scenario]\nroad = "cleats"\nspeed_kmh = 10\nduration_s = 1\n' + text)
        assert load_scenario_file(f).steering.closed_loop is closed, text


def test_plant_run_takes_the_driving_options() -> None:
    args = build_parser().parse_args(["run", "--road", "cleats", "--speed", "30", "--steer", "circle",
                                      "--circle-radius", "50", "--speed-profile", "brake", "--payload-kg", "150",
                                      "--tyre-stiffness-factor", "1.1"])
    steer = steering_from_args(args)
    assert steer.kind == "circle" and steer.circle_radius_m == 50.0 and steer.closed_loop
    assert speed_profile_from_args(args, args.speed).speed_kmh == (30.0, 30.0, 0.0)
    vp = vehicle_from_args(args)
    assert vp.mass_kg == pytest.approx(1963.3 + 150.0) and vp.tyre_stiffness_npm == pytest.approx(297_000.0)
    bare = build_parser().parse_args(["run", "--road", "cleats", "--speed", "30"])
    assert not steering_from_args(bare).closed_loop and speed_profile_from_args(bare, 30.0).is_constant
    assert vehicle_from_args(bare) == VehicleParams()


SIM = ("simulate", "--road", "cleats", "--speed", "20", "--duration", "1", "--out", "{d}/x.parquet")
BAD = [
    pytest.param([*SIM, "--steer", "circle", "--circle-radius", "3"], ("circle radius", "10 m"), id="tiny-circle"),
    pytest.param([*SIM, "--lane-offset", "2"], ("--lane-offset goes with --steer lane-change",), id="offset-alone"),
    pytest.param([*SIM, "--steer", "sine", "--path-start", "5"], ("--path-start", "lane-change or circle"),
                 id="path-start-with-sine"),
    pytest.param([*SIM, "--steer", "straight", "--steer-amplitude", "5"], ("--steer-amplitude goes with",),
                 id="amplitude-with-straight"),
    pytest.param([*SIM, "--steer", "u-turn"], ("--steer", "invalid choice"), id="unknown-steer"),
    pytest.param([*SIM, "--circle-radius", "inf", "--steer", "circle"], ("--circle-radius", "finite"),
                 id="infinite-radius"),
    pytest.param([*SIM, "--speed-profile", "warp"], ("--speed-profile 'warp'", "accelerate"), id="unknown-profile"),
    pytest.param([*SIM, "--speed-profile", "accelerate", "--speed-to", "10"], ("accelerate", "must exceed"),
                 id="accelerate-down"),
    pytest.param([*SIM, "--speed-to", "10"], ("--speed-to goes with",), id="speed-to-alone"),
    pytest.param([*SIM, "--speed-profile", "{d}/absent.csv"], ("absent.csv", "cannot read"), id="profile-missing"),
    pytest.param([*SIM, "--speed-profile", "{d}/words.csv"], ("words.csv", "not a number"), id="profile-words"),
    pytest.param([*SIM, "--speed-profile", "{d}/late.csv"], ("late.csv", "start at 0 s"), id="profile-late"),
    pytest.param([*SIM, "--speed-profile", "{d}/fast.csv"], ("starts at 50 km/h", "20 km/h"), id="profile-start"),
    pytest.param([*SIM, "--payload-kg", "-5"], ("--payload-kg", ">= 0"), id="negative-payload"),
    pytest.param([*SIM, "--payload-kg", "lots"], ("--payload-kg", "'lots'"), id="payload-words"),
    pytest.param([*SIM, "--tyre-stiffness-factor", "0"], ("--tyre-stiffness-factor", "positive"), id="zero-tyre"),
    pytest.param(["simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_radius.toml"],
                 ("s_radius.toml", "circle radius"), id="scenario-tiny-circle"),
    pytest.param(["simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_keep.toml"],
                 ("s_keep.toml", "lane_keeping", "true or false"), id="scenario-lane-keeping-type"),
    pytest.param(["simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_extra.toml"],
                 ("s_extra.toml", "circle steering takes no lane_offset_m"), id="scenario-wrong-key"),
    pytest.param(["simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_radius.toml", "--lane-offset", "1"],
                 ("--scenario", "--lane-offset"), id="scenario-and-steering-option"),
    pytest.param(["run", "--interface", "no-such-bus", "--road", "cleats", "--speed", "20", "--steer", "sine",
                  "--circle-radius", "30"], ("--circle-radius goes with --steer circle",), id="run-radius-with-sine"),
]


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("driving_bad_input")
    (d / "words.csv").write_text("time_s,speed_kmh\n0,20\n1,fast\n")
    (d / "late.csv").write_text("time_s,speed_kmh\n1,20\n2,30\n")
    (d / "fast.csv").write_text("time_s,speed_kmh\n0,50\n2,50\n")
    head = '[scenario]\nroad = "cleats"\nspeed_kmh = 10\nduration_s = 1\n[scenario.steering]\n'
    (d / "s_radius.toml").write_text(head + 'kind = "circle"\ncircle_radius_m = 2.0\n')
    (d / "s_keep.toml").write_text(head + 'kind = "straight"\nlane_keeping = "yes"\n')
    (d / "s_extra.toml").write_text(head + 'kind = "circle"\nlane_offset_m = 2.0\n')
    return d


@pytest.mark.parametrize(("argv", "says"), BAD)
def test_bad_driving_input_is_one_line_and_exit_2(argv: list[str], says: tuple[str, ...], bad: Path,
                                                  capfd: pytest.CaptureFixture[str]) -> None:
    code, err = plant([a.replace("{d}", str(bad)) for a in argv], capfd)
    assert "Traceback" not in err and code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    for word in says:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    assert not (bad / "x.parquet").exists()


def test_bad_driving_input_as_a_real_process(bad: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "plant", *[a.replace("{d}", str(bad)) for a in SIM], "--steer",
                           "circle", "--circle-radius", "3"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) == 1 and "circle radius" in proc.stderr
