"""Process faults on the real bench: kill -9 the ECU mid-run, restart it; SIGTERM to every node.

The plant must put its dampers on the fail-safe current within 3 cycles of the last command and
finish the run; a restarted ECU must go through INIT to ACTIVE and take control again; a SIGTERM
must end every node with exit code 0 and a complete log and record.
"""

from __future__ import annotations

import re
import signal
import time
from pathlib import Path

import numpy as np

from dbc.codec import Validity
from ecu.status_flags import EcuState
from ecu.virtual_sensor import SHIPPED_MODEL, VirtualSensor
from plant.sim_result import read_parquet
from rig.bench.decode import read_log
from rig.bench.launcher import Bench

READY_TIMEOUT_S = 60.0
DURATION_S = 13.0  # long enough for a restarted ECU that takes 6 s to start on a loaded machine


def _bench_up(bench: Bench, log: Path) -> list[str]:
    hub = bench.start("hub", ["-m", "rig.bench.hub", "--port", "0"])
    url = re.search(r"(ws://\S+)", hub.wait_ready("hub listening on", READY_TIMEOUT_S)).group(1)  # type: ignore[union-attr]
    bus = ["--interface", "remote", "--channel", url]
    bench.start("logger", ["-m", "rig.bench.logger", *bus, "--out", str(log)]).wait_ready("logger ready",
                                                                                       READY_TIMEOUT_S)
    return bus


def _ecu(bench: Bench, bus: list[str], name: str = "ecu"):
    ecu = bench.start(name, ["-m", "ecu", "run", "--controller", "skyhook-linear", *bus])
    ecu.wait_ready("READY", READY_TIMEOUT_S)
    return ecu


def test_kill_9_ecu_plant_fails_safe_within_3_cycles_and_a_restarted_ecu_takes_over(tmp_path: Path) -> None:
    log, rec_path = tmp_path / "bus.log", tmp_path / "plant.parquet"
    with Bench() as bench:
        bus = _bench_up(bench, log)
        ecu = _ecu(bench, bus)
        plant = bench.start("plant", ["-m", "plant", "run", "--mode", "realtime", "--road", "fatigue", "--speed", "20",
                                      "--duration", str(DURATION_S), "--record", str(rec_path), *bus])
        plant.wait_ready("READY", READY_TIMEOUT_S)
        time.sleep(3.0)
        ecu.proc.send_signal(signal.SIGKILL)
        ecu.proc.wait(5)
        time.sleep(1.0)
        _ecu(bench, bus, "ecu-again")
        assert plant.proc.wait(DURATION_S + 30) == 0, "".join(plant.stderr_tail)
        codes = bench.stop_all()
    assert codes["ecu"] == -signal.SIGKILL and codes["ecu-again"] == 0 and codes["logger"] == 0, codes

    steps_of_commands: list[int] = []
    step = -1
    statuses: list[tuple[int, int]] = []
    for frame in read_log(log):
        d = frame.decoded
        if d.validity & (Validity.BAD_CRC | Validity.BAD_LENGTH | Validity.UNKNOWN_ID) or d.name is None:
            continue
        if d.name == "RIG_STEP_SYNC":
            step = int(d.values["step"])
        elif d.name == "ECU_DAMPER_CMD":
            steps_of_commands.append(step)
        elif d.name == "ECU_STATUS":
            statuses.append((step, int(d.values["state"])))
    gaps = np.diff(steps_of_commands)
    k = int(np.argmax(gaps))
    last_before, first_after = steps_of_commands[k], steps_of_commands[k + 1]
    # away 1 s plus the new ECU's start-up: 1-3.3 s seen on 2 cores, the longest in a loaded phase
    assert 50 <= gaps[k] <= 700, gaps[k]
    rec = read_parquet(rec_path)
    flag = np.asarray(rec["damper_failsafe"])
    # record row i is the step integrated with what was applied after publishing step i - 1
    entered = next(i for i in range(last_before + 1, len(flag)) if flag[i] == 1)
    # In the log a command is placed by the step sync before it; in real time a command logged before
    # sync k + 1 can still reach the plant after its window k closed, so the log can be one cycle early.
    assert entered - (last_before + 1) <= 3 + 1, (last_before, entered)
    # Exactly, from the plant's side: 3 windows without a command after the last one it received.
    fresh = np.asarray(rec["command_fresh"]) > 0.5
    last_received = max(i for i in range(entered) if fresh[i])
    assert entered - last_received == 3, (last_received, entered)
    assert rec["failsafe_timeout"][entered] == 1
    warm_up = VirtualSensor.load(SHIPPED_MODEL).window - 1  # INIT (fail-safe) while its input history fills
    assert flag[first_after + warm_up + 2] == 0 and flag[-1] == 0  # the new ECU has control again
    # One event for the kill. On a saturated 2-core machine a real-time ECU can still miss 3 cycles now and
    # then (the timing problem of the real-time issue): such an extra event must be a short timeout.
    back = first_after + warm_up + 2
    assert rec["failsafe_events"][back - 1] == 1
    assert int(flag[back:].sum()) <= max(15, 0.02 * (len(flag) - back)), int(flag[back:].sum())
    after_restart_states = [state for st, state in statuses if st >= first_after]
    assert after_restart_states and after_restart_states[-1] == EcuState.ACTIVE
    assert EcuState.ACTIVE in after_restart_states[:20 + warm_up]  # INIT -> ACTIVE once its inputs are valid


def test_sigterm_to_each_node_exits_0_and_leaves_complete_files(tmp_path: Path) -> None:
    log, rec_path = tmp_path / "bus.log", tmp_path / "plant.parquet"
    with Bench() as bench:
        bus = _bench_up(bench, log)
        ecu = _ecu(bench, bus)
        plant = bench.start("plant", ["-m", "plant", "run", "--mode", "realtime", "--road", "fatigue", "--speed", "20",
                                      "--record", str(rec_path), *bus])  # endless: only a signal ends it
        plant.wait_ready("READY", READY_TIMEOUT_S)
        time.sleep(2.0)
        codes = {c.name: bench.stop(c) for c in reversed(bench.children)}  # SIGTERM, plant first, hub last
    assert codes == {"plant": 0, "ecu": 0, "logger": 0, "hub": 0}, codes
    for child in bench.children:
        assert child.proc.poll() is not None
    rec = read_parquet(rec_path)
    assert len(rec) > 100
    lines = log.read_text().splitlines()
    assert lines and all(re.fullmatch(r"\(\d+\.\d{6}\) \S+ [0-9A-F]{3}#[0-9A-F]*", ln) for ln in lines)
    syncs = [f.decoded for f in read_log(log) if f.decoded.name == "RIG_STEP_SYNC"]
    assert int(syncs[-1].values["step"]) >= len(rec) - 2  # nothing the plant sent before the signal is missing
    assert ecu.proc.returncode == 0
