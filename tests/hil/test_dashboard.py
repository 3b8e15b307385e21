"""The live dashboard in a real browser, on a running bench (``rig up --dashboard``).

Headless chromium opens the printed URL; the page must connect, its plots must receive data and keep
updating, and frames with a broken CRC sent onto the bus must show in the ECU's fault timeline. The
test saves a screenshot of the page (``dashboard.png`` in the test's folder). Update rate and latency
are measured by ``benchmarks/dashboard_load.py``, not asserted here: this machine is shared.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import can

from dbc.codec import Transmitter
from dbc.contract import default_contract
from tests.browser import headless_chromium

STATS = "return window.dashboard && {updates: dashboard.updates, draws: dashboard.draws, points: dashboard.points, " \
        "faults: dashboard.faultsSeen, state: dashboard.state, connected: dashboard.connected}"


def _wait(driver, predicate, timeout_s: float = 30.0) -> dict:
    deadline = time.monotonic() + timeout_s
    stats: dict = {}
    while time.monotonic() < deadline:
        stats = driver.execute_script(STATS) or {}
        if predicate(stats):
            return stats
        time.sleep(0.2)
    raise AssertionError(f"the page did not get there within {timeout_s:g} s: {stats}")


def _bad_crc_frames(n: int) -> list[can.Message]:
    """PLANT_IMU_ACCEL frames whose CRC byte is wrong (as a corrupted bus would deliver them)."""
    tx = Transmitter(default_contract())
    out = []
    for _ in range(n):
        frame_id, data = tx.frame("PLANT_IMU_ACCEL", {"accel_x": 0.0, "accel_y": 0.0, "accel_z": 9.81})
        out.append(can.Message(arbitration_id=frame_id, data=bytes([data[0] ^ 0xFF]) + data[1:], is_extended_id=False))
    return out


def test_dashboard_shows_a_running_bench_and_an_injected_fault(tmp_path: Path) -> None:
    up = subprocess.Popen([sys.executable, "-m", "rig", "up", "--road", "cleats", "--speed", "20", "--port", "0",
                           "--dashboard", "--dashboard-port", "0"], cwd=tmp_path, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)
    try:
        first = up.stdout.readline()  # type: ignore[union-attr]
        m = re.search(r"hub (ws://\S+) .*; dashboard (http://127\.0\.0\.1:\d+/);", first)
        assert m, first + up.stderr.read()  # type: ignore[union-attr]
        hub, page = m.group(1), m.group(2)
        with headless_chromium() as driver:
            driver.get(page)
            assert driver.title == "Suspension bench, live"
            before = _wait(driver, lambda s: s.get("connected") and s.get("updates", 0) >= 10
                           and s["points"].get("vs-fl", 0) > 50 and s["points"].get("current-plot", 0) > 50)
            assert before["state"] == "ACTIVE" and "CRC" not in before["faults"]
            later = _wait(driver, lambda s: s["draws"] >= before["draws"] + 10)
            assert later["points"]["body-plot"] > 0  # estimates, currents and the body all plotted, still updating

            with can.Bus(interface="remote", channel=hub) as bus:
                for msg in _bad_crc_frames(100):
                    bus.send(msg)
                    time.sleep(0.005)
            after = _wait(driver, lambda s: "CRC" in s["faults"])
            flags = driver.find_element("id", "faults").text
            assert "CRC" in flags, flags  # the page lists the flag, and its timeline row is drawn
            rows = driver.execute_script("return Object.keys(window.dashboard && last ? last.faults : {})")
            assert "CRC" in rows
            assert after["updates"] > later["updates"]
            time.sleep(1.0)
            shot = tmp_path / "dashboard.png"
            driver.save_screenshot(str(shot))
            assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
            print(f"screenshot: {shot}")
    finally:
        up.send_signal(signal.SIGINT)
        out, err = up.communicate(timeout=60)
    assert up.returncode == 0, err
    assert "exit codes" not in out, out  # every process, the dashboard too, stopped cleanly
