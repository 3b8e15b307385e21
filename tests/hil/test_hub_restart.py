"""Stop the hub mid-run: the plant and the ECU report it, reconnect when it is back, and the run goes on."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

from rig.bench.launcher import Bench, Child

DURATION_S = 12.0
RATE_HZ = 100.0
READY_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def stderr_of(child: Child) -> str:
    time.sleep(0.2)  # the pump thread reads the last lines after the exit
    return "".join(child.stderr_tail)


def start_hub(bench: Bench, name: str, port: int) -> Child:
    hub = bench.start(name, ["-m", "rig.bench.hub", "--port", str(port)])
    hub.wait_ready("hub listening on", READY_TIMEOUT_S)
    return hub


def test_nodes_reconnect_after_a_hub_restart(tmp_path: Path) -> None:
    port = free_port()
    url = f"ws://127.0.0.1:{port}/"
    bus = ["--interface", "remote", "--channel", url]
    with Bench(grace_s=5.0) as bench:
        hub = start_hub(bench, "hub", port)
        ecu = bench.start("ecu", ["-m", "ecu", "run", *bus, "--controller", "passive"])
        ecu.wait_ready("READY", READY_TIMEOUT_S)
        plant = bench.start("plant", ["-m", "plant", "run", "--mode", "realtime", "--road", "cleats", "--speed", "20",
                                      "--duration", str(DURATION_S), *bus, "--record", str(tmp_path / "plant.parquet")])
        plant.wait_ready("READY", READY_TIMEOUT_S)
        time.sleep(3.0)
        assert plant.proc.poll() is None
        assert bench.stop(hub) == 0  # SIGTERM: the hub closes every client connection
        time.sleep(1.5)
        start_hub(bench, "hub-again", port)  # the same port, right away
        plant_rc = plant.proc.wait(timeout=DURATION_S + 30.0)
        ecu_rc = bench.stop(ecu)
        plant_err, ecu_err = stderr_of(plant), stderr_of(ecu)

    assert plant_rc == 0, plant_err
    assert ecu_rc == 0, ecu_err
    for name, err in (("plant", plant_err), ("ecu", ecu_err)):
        assert "bus lost: " in err and f"reconnecting to remote {url} every 0.5 s" in err, (name, err)
        assert "bus back after " in err, (name, err)
        assert "Traceback" not in err, (name, err)
    summary = [line for line in plant_err.splitlines() if line.startswith("plant {")]
    assert len(summary) == 1, plant_err
    stats = json.loads(summary[0].removeprefix("plant "))
    steps = DURATION_S * RATE_HZ
    assert stats["steps"] == steps
    # about 3 s of commands before the outage; over 450 means the loop ran again for 1.5 s or more after the
    # restart, however long the outage took on a loaded machine
    assert stats["commands_applied"] > 450, stats
    assert stats["commands_applied"] < steps - 100, stats  # and the outage did cost commands
    assert (tmp_path / "plant.parquet").is_file()


def test_lockstep_run_survives_a_hub_restart(tmp_path: Path) -> None:
    """The plant publishes its waiting step again after the reconnect; the ECU answers; the run completes."""
    port = free_port()
    bus = ["--interface", "remote", "--channel", f"ws://127.0.0.1:{port}/"]
    steps = 2500
    with Bench(grace_s=5.0) as bench:
        hub = start_hub(bench, "hub", port)
        ecu = bench.start("ecu", ["-m", "ecu", "run", *bus, "--controller", "passive"])
        ecu.wait_ready("READY", READY_TIMEOUT_S)
        plant = bench.start("plant", ["-m", "plant", "run", "--mode", "lockstep", "--road", "cleats", "--speed", "20",
                                      "--duration", str(steps / RATE_HZ), *bus])
        plant.wait_ready("READY", READY_TIMEOUT_S)
        time.sleep(1.0)
        assert plant.proc.poll() is None
        bench.stop(hub)
        time.sleep(1.0)
        start_hub(bench, "hub-again", port)
        plant_rc = plant.proc.wait(timeout=120.0)
        plant_err = stderr_of(plant)
    assert plant_rc == 0, plant_err
    stats = json.loads(next(ln for ln in plant_err.splitlines() if ln.startswith("plant {")).removeprefix("plant "))
    assert stats["steps"] == steps and stats["commands_applied"] == steps - 1
    assert stats["resends"] >= 1, stats
