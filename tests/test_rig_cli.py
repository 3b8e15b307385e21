"""The ``rig`` command as a user runs it: exit codes, no orphans, decode."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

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
    assert "exit codes: plant 0, ecu 0, logger 0, hub 0" in proc.stdout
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


def test_rig_run_refuses_a_bad_model_or_road_before_starting_anything(tmp_path: Path) -> None:
    (tmp_path / "broken.onnx").write_bytes(b"not a model")
    for bad, says in ((["--road", "parallel", "--model", "broken.onnx"], "broken.onnx"),
                      (["--road", "cleets"], "did you mean cleats?")):
        proc = rig("run", *bad, "--speed", "20", "--duration", "3", "--controller", "skyhook-2state",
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
