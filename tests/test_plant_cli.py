"""The ``plant`` command as a user runs it: real processes, real files, exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant.layout import CHANNELS
from plant.roads.registry import make_road
from plant.sim_result import read_parquet


def plant(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "plant", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300)


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    for w in words:
        assert w in lines[0]


def test_simulate_writes_parquet_with_time_and_design_channels(tmp_path: Path) -> None:
    out = tmp_path / "run.parquet"
    proc = plant("simulate", "--road", "parallel", "--speed", "20", "--duration", "5", "--out", str(out),
                 "--plot", str(tmp_path / "run.png"))
    assert proc.returncode == 0, proc.stderr
    assert "az_cog   RMS" in proc.stdout
    res = read_parquet(out)
    assert res.names == ["time", *CHANNELS]
    assert len(res) == 500
    np.testing.assert_allclose(res["time"][:3], [0.01, 0.02, 0.03])
    assert res.metadata["road"] == "parallel" and res.metadata["speed_kmh"] == 20.0
    assert (tmp_path / "run.png").stat().st_size > 10_000
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


def test_simulate_on_a_crg_road_exported_by_the_plant(tmp_path: Path) -> None:
    crg = tmp_path / "cleats.crg"
    assert plant("roads", "export", "cleats", "--out", str(crg), "--length", "60").returncode == 0
    out = tmp_path / "crg.parquet"
    proc = plant("simulate", "--road", str(crg), "--speed", "10", "--duration", "8", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == ""
    direct = tmp_path / "direct.parquet"
    assert plant("simulate", "--road", "cleats", "--speed", "10", "--duration", "8", "--out", str(direct),
                 "--quiet").returncode == 0
    a, b = read_parquet(out), read_parquet(direct)
    # same road through a file: the same ride, to the road file's float32 precision
    np.testing.assert_allclose(a["az_cog"], b["az_cog"], atol=1e-3)


def test_roads_plot_and_list(tmp_path: Path) -> None:
    png = tmp_path / "fatigue.png"
    proc = plant("roads", "plot", "fatigue", "--out", str(png))
    assert proc.returncode == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    listing = plant("roads", "list")
    assert listing.returncode == 0
    assert {line.split()[0] for line in listing.stdout.splitlines()} >= {"parallel", "angled", "cleats", "fatigue",
                                                                          "iso8608-A", "iso8608-H"}


def test_params_output_loads_back(tmp_path: Path) -> None:
    proc = plant("params")
    assert proc.returncode == 0
    toml = tmp_path / "v.toml"
    toml.write_text(proc.stdout.replace("mass_kg = 1963.3", "mass_kg = 2100.0"))
    out = tmp_path / "r.parquet"
    run = plant("simulate", "--road", "parallel", "--speed", "10", "--duration", "2", "--out", str(out), "--params",
                str(toml), "--quiet")
    assert run.returncode == 0, run.stderr
    fz = sum(read_parquet(out)[f"tyre_force_{c}"][0] for c in ("fl", "fr", "rl", "rr"))
    assert fz == pytest.approx(2100.0 * 9.80665, rel=0.02)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["simulate", "--road", "moon", "--speed", "20", "--out", "x.parquet"], ["unknown road 'moon'", "parallel"]),
        (["simulate", "--road", "cleats", "--speed", "-5", "--out", "x.parquet"], ["--speed", ">= 0"]),
        (["simulate", "--road", "cleats", "--speed", "fast", "--out", "x.parquet"], ["--speed", "fast"]),
        (["simulate", "--road", "cleats", "--speed", "20", "--duration", "0", "--out", "x.parquet"], ["--duration"]),
        (["simulate", "--road", "cleats", "--speed", "20", "--rate", "300", "--out", "x.parquet"], ["divide"]),
        (["simulate", "--speed", "20", "--out", "x.parquet"], ["--road"]),
        (["roads", "export", "moon", "--out", "x.crg"], ["unknown road"]),
        (["frobnicate"], ["invalid choice"]),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(tmp_path: Path, args: list[str], words: list[str]) -> None:
    assert_one_line_error(plant(*args, cwd=tmp_path), *words)
    assert not (tmp_path / "x.parquet").exists()


def test_bad_files_give_one_line_naming_the_file(tmp_path: Path) -> None:
    bad_crg = tmp_path / "broken.crg"
    bad_crg.write_bytes(b"\x00\x01 not a crg file")
    assert_one_line_error(plant("simulate", "--road", str(bad_crg), "--speed", "10", "--out", "x.parquet",
                                cwd=tmp_path), "broken.crg")
    assert_one_line_error(plant("simulate", "--road", str(tmp_path / "missing.crg"), "--speed", "10", "--out",
                                "x.parquet", cwd=tmp_path), "missing.crg")
    cases = {
        "syntax.toml": ("[vehicle\nmass_kg = 1", "not valid TOML"),
        "negative.toml": ("[vehicle]\nmass_kg = -1963.3\n", "mass_kg"),
        "nan.toml": ("[vehicle]\nspring_front_npm = nan\n", "spring_front_npm"),
        "typo.toml": ("[vehicle]\nmas_kg = 1963.3\n", "mas_kg"),
        "damper.toml": ("[vehicle.damper]\ncurrent_max_a = 0.1\n", "current_max_a"),
    }
    for name, (text, word) in cases.items():
        (tmp_path / name).write_text(text)
        assert_one_line_error(plant("simulate", "--road", "cleats", "--speed", "10", "--out", "x.parquet",
                                    "--params", name, cwd=tmp_path), name, word)


def test_road_too_short_for_the_run_is_reported(tmp_path: Path) -> None:
    crg = tmp_path / "short.crg"
    from plant.roads.crg import write_crg
    write_crg(make_road("parallel", length_m=30.0), crg)
    assert_one_line_error(plant("simulate", "--road", str(crg), "--speed", "25", "--duration", "30", "--out",
                                "x.parquet", "--road-repeat", "off", cwd=tmp_path), "short.crg", "30.00 m long",
                          "needs", "--road-repeat")
    # by default a short file is repeated (mirrored) until the run is covered
    ok = plant("simulate", "--road", str(crg), "--speed", "25", "--duration", "30", "--out", "x.parquet", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr


def test_steering_series_from_csv(tmp_path: Path) -> None:
    (tmp_path / "steer.csv").write_text("time_s,angle_deg\n0,0\n1,30\n5,30\n")
    out = tmp_path / "s.parquet"
    proc = plant("simulate", "--road", "parallel", "--speed", "20", "--duration", "3", "--out", str(out),
                 "--steer", "series", "--steer-file", "steer.csv", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    res = read_parquet(out)
    assert res["steer_wheel_angle"][-1] == pytest.approx(np.radians(30.0))
    assert res["steer_wheel_rate"][50] == pytest.approx(np.radians(30.0))
    assert res["yaw_rate"][-1] > 0.01  # the car turns left
    (tmp_path / "bad.csv").write_text("t,a\n0,0\n")
    assert_one_line_error(plant("simulate", "--road", "parallel", "--speed", "20", "--out", "x.parquet",
                                "--steer", "series", "--steer-file", "bad.csv", cwd=tmp_path), "bad.csv")


def test_sigterm_mid_run_leaves_no_partial_file(tmp_path: Path) -> None:
    import signal
    import time
    proc = subprocess.Popen([sys.executable, "-m", "plant", "simulate", "--road", "iso8608-C", "--speed", "5",
                             "--duration", "1500", "--rate", "1000", "--out", "big.parquet"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
