"""The ``rig`` command as a user runs it: exit codes, no orphans, decode."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from tests.onnx_factory import wheel_speed_model


def rig(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rig", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def _children_of(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def test_rig_run_writes_a_decodable_log(tmp_path: Path) -> None:
    model = wheel_speed_model(tmp_path / "vs.onnx")
    proc = rig("run", "--road", "parallel", "--speed", "20", "--duration", "3", "--controller", "skyhook-2state",
               "--model", str(model), "--log", "run.log", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "exit codes" not in out  # printed only when a process failed
    ride = re.search(r"^ride: RMS az (\d+\.\d+) m/s\^2, a_w (\d+\.\d+) m/s\^2 .* over 3\.0 s, "
                     r"controller skyhook-2state", out, re.M)
    assert ride and 0.05 < float(ride.group(2)) < float(ride.group(1)) * 1.5, out  # a_w: Wk-weighted az
    assert re.search(r"^ECU states: ACTIVE \d+ \(\d+ %\)", out, re.M), out
    assert re.search(r"^ECU: cycles 29\d, .*, longest cycle \d+ us; last input frame to encoded command "
                     r"p50 \d+ us, p99 \d+ us$", out, re.M), out
    assert re.search(r"^plant: steps 300, commands applied 29\d, invalid frames 0, missed cycles 0", out, re.M), out
    assert re.search(r"^bus: frame-to-command latency p50 \d+\.\d\d ms, p99 \d+\.\d\d ms; commands outside the "
                     r"damper's range 0, sensor values saturated to their DBC range \d+; \d+\.\dx real time$",
                     out, re.M), out
    assert "steps 300.0" not in out
    dec = rig("decode", "run.log", "--out", "run.parquet", cwd=tmp_path)
    assert dec.returncode == 0, dec.stderr
    table = pq.read_table(tmp_path / "run.parquet").to_pydict()
    assert set(table["validity"]) == {"OK"}
    assert {"PLANT_IMU_ACCEL", "ECU_DAMPER_CMD", "RIG_STEP_SYNC"} <= set(table["message"])
    text = rig("decode", "run.log", cwd=tmp_path).stdout.splitlines()
    assert any("ECU_DAMPER_CMD" in ln and "step_echo: " in ln and " A," in ln for ln in text)  # units, as cantools
    assert any("ECU_STATUS" in ln and "state: ACTIVE" in ln for ln in text)  # the DBC's value table
    # other tools read both files: cantools decodes the candump log with the DBC
    dbc = Path(__file__).resolve().parent.parent / "dbc" / "suspension.dbc"
    with (tmp_path / "run.log").open() as fh:
        ct = subprocess.run([sys.executable, "-m", "cantools", "decode", str(dbc)], stdin=fh, capture_output=True,
                            text=True, timeout=120)
    assert ct.returncode == 0, ct.stderr
    assert "PLANT_WHEEL_SPEEDS_R(" in ct.stdout and "current_fl:" in ct.stdout


def test_rig_run_refuses_a_bad_model_road_or_file_before_starting_anything(tmp_path: Path) -> None:
    (tmp_path / "broken.onnx").write_bytes(b"not a model")
    (tmp_path / "law.toml").write_text("[controller]\nd_mni = 1000.0\n")
    (tmp_path / "car.toml").write_text("mas_kg = 1\n")
    (tmp_path / "trimmed.dbc").write_text("VERSION \"\"\n")
    for bad, says in ((["--road", "parallel", "--model", "broken.onnx"], "broken.onnx"),
                      (["--road", "cleets"], "did you mean cleats?"),
                      (["--road", "parallel", "--controller-params", "law.toml"], "d_mni"),
                      (["--road", "parallel", "--params", "law.toml"], "d_mni"),  # the old name
                      (["--road", "parallel", "--vehicle", "car.toml"], "mas_kg"),
                      (["--road", "parallel", "--dbc", "trimmed.dbc"], "trimmed.dbc")):
        proc = rig("run", *bad, "--speed", "20", "--duration", "3", "--controller", "skyhook-linear",
                   "--log", "run.log", cwd=tmp_path)
        assert proc.returncode == 2 and says in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert not (tmp_path / "run.log").exists()  # no logger (nor hub, ECU, plant) was started


def test_rig_up_stops_everything_on_sigterm(tmp_path: Path) -> None:
    p = subprocess.Popen([sys.executable, "-m", "rig", "up", "--road", "parallel", "--speed", "10", "--log",
                          "up.log"], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(_children_of(p.pid)) < 4:
        time.sleep(0.2)
    kids = _children_of(p.pid)
    assert len(kids) == 4, kids  # hub, logger, ecu, plant
    log = tmp_path / "up.log"
    while time.monotonic() < deadline and (not log.exists() or log.stat().st_size < 20_000):
        time.sleep(0.2)  # the bench is up once frames are being logged
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    for pid in kids:
        assert not os.path.exists(f"/proc/{pid}") or "zombie" in Path(f"/proc/{pid}/status").read_text()
    lines = (tmp_path / "up.log").read_text().splitlines()
    assert len(lines) > 100 and all(ln.startswith("(") for ln in lines)


def _up(tmp_path: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "rig", "up", "--road", "parallel", "--speed", "10", "--port", "0",
                             *extra], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_rig_up_says_running_only_once_the_plant_steps_and_prints_a_hub_url_to_attach_to(tmp_path: Path) -> None:
    import can

    p = _up(tmp_path)
    try:
        first = p.stdout.readline()  # type: ignore[union-attr]
        m = re.search(r"^bench up: plant stepping in real time; hub (ws://127\.0\.0\.1:\d+/)", first)
        assert m, first + p.stderr.read()  # type: ignore[union-attr]
        with can.Bus(interface="remote", channel=m.group(1)) as bus:  # a tool attaching to the printed URL
            received = [bus.recv(2.0) for _ in range(30)]
        assert all(msg is not None for msg in received)  # frames flow at once: the plant steps, the ECU answers
        ids = {msg.arbitration_id for msg in received if msg is not None}
        assert len(ids) >= 3
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    steps = re.search(r"^plant: steps (\d+),", out, re.M)
    assert steps and int(steps.group(1)) > 10, out
    assert re.search(r"^plant: .*, woke late by p99 \d+ us, max \d+ us$", out, re.M), out  # real time: the pacer
    assert re.search(r"^ride: RMS az \d+\.\d+ m/s\^2 over \d+ steps", out, re.M), out


def test_rig_up_stopped_before_the_plant_steps_exits_1(tmp_path: Path) -> None:
    p = _up(tmp_path)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not _children_of(p.pid):
        time.sleep(0.05)  # the hub is starting: the bench is not up yet
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 1, (out, err)
    assert "bench up" not in out
    assert "the plant ran no step (stopped during start-up)" in err and "Traceback" not in err


def test_rig_run_tuned_runs_the_headline_setting_over_the_bus(tmp_path: Path) -> None:
    """--tuned comfort: the ECU process gets the shipped tuned setting; the record equals the in-process loop."""
    import numpy as np

    from rig.comfort.runs import System, simulate
    from rig.comfort.tuned import load_tuned

    proc = rig("run", "--road", "cleats", "--speed", "20", "--duration", "3", "--controller", "mixed-sh-add",
               "--tuned", "comfort", "--record", "rec.parquet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "controller mixed-sh-add (tuned for comfort)" in proc.stdout
    bus = pq.read_table(tmp_path / "rec.parquet").column("az_cog").to_numpy()
    params = load_tuned().params("mixed-sh-add", "comfort")
    assert params != {}  # a real setting, not the law's defaults
    ref = simulate(System("tuned", "mixed-sh-add", params=params), "cleats", 20.0, duration_s=3.0)  # in-process
    assert len(bus) == 300 and np.max(np.abs(bus - ref["az_cog"])) <= 1e-9
    untuned = simulate(System("defaults", "mixed-sh-add"), "cleats", 20.0, duration_s=3.0)
    assert np.max(np.abs(bus - untuned["az_cog"])) > 1e-3  # the setting made a difference


def test_rig_run_tuned_outside_the_tuning_speeds_is_the_passive_equivalent_car_over_the_bus(tmp_path: Path) -> None:
    """At 100 km/h (tuned at 10-80) the ECU process holds the damper's own setting: the plant counts no fail-safe
    event for it, and the record is the passive-equivalent car's (ecu/law_domain.py)."""
    import numpy as np

    from rig.comfort.runs import passive_equivalent, simulate

    road = "iso8608-B:seed=101"
    proc = rig("run", "--road", road, "--speed", "100", "--duration", "3", "--controller", "mixed-sh-add",
               "--tuned", "comfort", "--record", "rec.parquet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    held = re.search(r"(\d+) cycles held at the damper's own setting \(speed outside the law's speed domain\)",
                     proc.stdout)
    assert held is not None and int(held.group(1)) > 250, proc.stdout
    assert "fail-safe events 0" in proc.stdout
    bus = pq.read_table(tmp_path / "rec.parquet").column("az_cog").to_numpy()
    ref = simulate(passive_equivalent(), road, 100.0, duration_s=3.0)["az_cog"]
    assert len(bus) == 300 and np.max(np.abs(bus - ref)) <= 1e-9


def test_rig_run_warns_when_the_guard_will_hold_a_passive_trained_network_and_no_guard_runs_the_law(
        tmp_path: Path) -> None:
    """The thesis network never saw a law's dampers: the user is told before the run, and --no-guard reaches the
    ECU process (chapter 4 on the bench, as the thesis ran it)."""
    thesis = str(Path(__file__).resolve().parent.parent / "ecu" / "models" / "thesis-mlp")
    base = ("run", "--road", "cleats", "--speed", "20", "--duration", "2", "--model", thesis,
            "--controller", "skyhook-linear")
    guarded = rig(*base, cwd=tmp_path)
    assert guarded.returncode == 0, guarded.stderr
    assert "rig: warning: the virtual sensor was trained under damper policy passive only" in guarded.stderr
    assert "--no-guard runs the law on it" in guarded.stderr and "VS_OUT_OF_DOMAIN" in guarded.stdout
    assert "ACTIVE" not in guarded.stdout
    free = rig(*base, "--no-guard", cwd=tmp_path)
    assert free.returncode == 0, free.stderr
    assert "warning" not in free.stderr and "ECU faults: none" in free.stdout and "ACTIVE" in free.stdout


def test_rig_run_tuned_refuses_a_law_without_a_setting_or_a_second_parameter_source(tmp_path: Path) -> None:
    (tmp_path / "law.toml").write_text("[controller]\nd_min = 1000.0\n")
    for extra, says in ((["--controller", "passive"], "no tuned setting; tuned laws: skyhook-linear"),
                        (["--controller-params", "law.toml"], "not both")):
        proc = rig("run", "--road", "parallel", "--speed", "20", "--duration", "3", "--tuned", "comfort", *extra,
                   "--log", "run.log", cwd=tmp_path)
        assert proc.returncode == 2 and says in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
        assert not (tmp_path / "run.log").exists()


def test_rig_run_tuned_says_when_the_setting_broke_its_modes_limits_on_the_tuning_set(
        capsys: pytest.CaptureFixture[str]) -> None:
    """A law's best tuning-set setting may still break the mode's limits (no setting its search visited met
    them): the run goes ahead, and the user is told so and which law the mode proposes; a setting within them
    says nothing."""
    import argparse

    from rig.cli.bench_checks import tuned_setting
    from rig.comfort.tuned import load_tuned

    tuned, seen = load_tuned(), set()
    for law, modes in tuned.laws.items():
        for mode, record in modes.items():
            args = argparse.Namespace(tuned=mode, params=None, controller=law, parser=None, quiet=False)
            assert tuned_setting(args) == tuned.params(law, mode)
            err = capsys.readouterr().err
            seen.add(record["meets_limits"])
            if record["meets_limits"]:
                assert err == ""
            else:
                assert len(err.strip().splitlines()) == 1 and "breaks the mode's limits" in err
                assert ("% cap on the gap to its oracle twin" in err) == ("max_oracle_gap_pct" in record["search"])
                assert f"proposed law is {tuned.proposed_law(mode)}" in err
            tuned_setting(argparse.Namespace(tuned=mode, params=None, controller=law, parser=None, quiet=True))
            assert capsys.readouterr().err == ""  # --quiet: nothing on success
    assert seen == {True, False}  # the shipped file has both kinds
