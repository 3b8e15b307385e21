"""The fault proxy and the flood node end to end over two rig hubs, and the ``rig inject`` command."""

from __future__ import annotations

import json
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import can
import pytest

from dbc.bus.config import BusConfig, close_bus, open_bus
from dbc.codec import Receiver, Transmitter, Validity, decode, encode
from dbc.contract import default_contract
from rig.bench.hub import Hub
from rig.injection.flood import FloodNode
from rig.injection.proxy import EVENTS_FORMAT, FaultProxy, SimClock
from rig.injection.spec import parse_fault

C = default_contract()
ROOT = Path(__file__).resolve().parent.parent
SYNC = C.by_name("RIG_STEP_SYNC")


class Collector(can.Listener):
    """Every frame a bus receives, with the monotonic time it arrived."""

    def __init__(self) -> None:
        self.frames: list[tuple[float, can.Message]] = []
        self._cond = threading.Condition()

    def on_message_received(self, msg: can.Message) -> None:
        with self._cond:
            self.frames.append((time.monotonic(), msg))
            self._cond.notify_all()

    def wait_for(self, n: int, timeout_s: float = 5.0, quiet_s: float = 0.3) -> list[can.Message]:
        """Wait until ``n`` frames arrived (then ``quiet_s`` more for extras), or the timeout."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while len(self.frames) < n and time.monotonic() < deadline:
                self._cond.wait(0.05)
        time.sleep(quiet_s)
        with self._cond:
            return [m for _, m in self.frames]


class Bench:
    """plant side: a sender on hub A; ECU side: a receiver (and a sender) on hub B; the proxy between."""

    def __init__(self, hub_a: Hub, hub_b: Hub) -> None:
        self.hub_a, self.hub_b = hub_a, hub_b
        self.buses: list[can.BusABC] = []
        self.plant = self.bus(hub_a)
        self.ecu = self.bus(hub_b)
        self.at_plant, self.at_ecu = Collector(), Collector()
        self.notifiers = [can.Notifier(self.plant, [self.at_plant], timeout=0.05),
                          can.Notifier(self.ecu, [self.at_ecu], timeout=0.05)]
        self.tx_plant, self.tx_ecu = Transmitter(), Transmitter()

    def bus(self, hub: Hub) -> can.BusABC:
        b = open_bus(BusConfig("remote", hub.url))
        self.buses.append(b)
        return b

    def proxy(self, a_to_b: tuple[str, ...] = (), b_to_a: tuple[str, ...] = ()) -> FaultProxy:
        return FaultProxy(self.bus(self.hub_a), self.bus(self.hub_b), [parse_fault(t) for t in a_to_b],
                          [parse_fault(t) for t in b_to_a], names=("plant", "ecu")).start()

    def send_plant(self, name: str, **values: float) -> None:
        spec = C.by_name(name)
        full = {s: 0.0 for s in spec.signal_names} | values
        fid, data = self.tx_plant.frame(name, full)
        self.plant.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))

    def sync(self, step: int, sim_time: float) -> None:
        self.send_plant("RIG_STEP_SYNC", step=step, sim_time=sim_time)

    def close(self) -> None:
        for n in self.notifiers:
            n.stop()
        for b in self.buses:
            close_bus(b)


@pytest.fixture
def bench() -> Iterator[Bench]:
    with Hub() as a, Hub() as b:
        bench = Bench(a, b)
        try:
            yield bench
        finally:
            bench.close()


def ids(msgs: list[can.Message], name: str) -> list[can.Message]:
    fid = C.by_name(name).frame_id
    return [m for m in msgs if m.arbitration_id == fid]


def test_without_faults_every_frame_crosses_both_ways_unchanged(bench: Bench) -> None:
    proxy = bench.proxy()
    for k in range(20):
        bench.send_plant("PLANT_IMU_ACCEL", accel_z=k * 0.01)
        fid, data = bench.tx_ecu.frame("ECU_DAMPER_CMD", {s: 0.5 if s.startswith("current") else 0.0
                                                          for s in C.by_name("ECU_DAMPER_CMD").signal_names})
        bench.ecu.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    at_ecu, at_plant = bench.at_ecu.wait_for(20), bench.at_plant.wait_for(20)
    proxy.stop()
    rx = Receiver()
    assert [round(rx.receive(m.arbitration_id, m.data).values["accel_z"], 3) for m in at_ecu] == \
        [round(k * 0.01, 3) for k in range(20)]
    assert rx.invalid_frames == 0 and len(at_plant) == 20
    assert all(Receiver().receive(m.arbitration_id, m.data).ok for m in at_plant)


def test_drop_inside_the_simulated_time_window(bench: Bench, tmp_path: Path) -> None:
    proxy = bench.proxy(a_to_b=("drop:PLANT_IMU_ACCEL,start=3,stop=6",))
    for k in range(100):  # as the plant does: sensor frames, then the sync of that step
        bench.send_plant("PLANT_IMU_ACCEL", accel_z=k * 0.01)
        bench.sync(k, k * 0.1)
    got = bench.at_ecu.wait_for(100 + 70)
    proxy.stop()
    proxy.write_events(tmp_path / "events.json")
    seen = {round(decode(m.arbitration_id, m.data, last_counter=None).values["accel_z"] * 100)
            for m in ids(got, "PLANT_IMU_ACCEL")}
    # frame k is judged at the time of sync k-1: dropped while (k-1) * 0.1 is in [3, 6)
    assert set(range(100)) - seen == set(range(31, 61))
    assert len(ids(got, "RIG_STEP_SYNC")) == 100
    events = json.loads((tmp_path / "events.json").read_text())
    assert events["format"] == EVENTS_FORMAT and events["sync_frames"] == 100
    assert [p.name for p in tmp_path.iterdir()] == ["events.json"]  # no temporary file left behind
    fault, = events["faults"]
    assert fault["where"] == "plant->ecu" and fault["text"] == "drop:PLANT_IMU_ACCEL,start=3,stop=6"
    assert fault["spec"]["kind"] == "drop" and fault["counters"]["dropped"] == 30
    window, = fault["windows"]
    assert (window["on_sim_time"], window["off_sim_time"]) == (3.0, 6.0)
    assert events["started_wall_time"] <= window["on_wall_time"] <= window["off_wall_time"]
    assert events["directions"]["plant->ecu"]["dropped"] == 30


def test_delay_holds_one_message_and_not_the_others(bench: Bench) -> None:
    proxy = bench.proxy(a_to_b=("delay:PLANT_IMU_ACCEL,delay=0.05",))
    for k in range(15):
        bench.send_plant("PLANT_IMU_ACCEL", accel_z=k * 0.01)  # delayed ...
        bench.send_plant("PLANT_IMU_RATES", yaw_rate=k * 0.01)  # ... sent right after it, not delayed
        time.sleep(0.02)
    bench.at_ecu.wait_for(30)
    proxy.stop()
    arrivals: dict[tuple[str, int], float] = {}
    order = []
    for t, m in bench.at_ecu.frames:
        d = decode(m.arbitration_id, m.data, last_counter=None)
        assert d.ok
        arrivals[(d.name, d.counter)] = t
        order.append(d.name)
    lags = [arrivals[("PLANT_IMU_ACCEL", c)] - arrivals[("PLANT_IMU_RATES", c)] for c in range(15)]
    assert abs(statistics.median(lags) - 0.05) < 0.005, lags
    assert order[0] == "PLANT_IMU_RATES"  # overtaken: the delay did not block the frame behind it


def test_duplicate_both_ways_by_sender(bench: Bench) -> None:
    proxy = bench.proxy(a_to_b=("duplicate:PLANT_IMU_ACCEL",), b_to_a=("duplicate:ECU_DAMPER_CMD",))
    for _ in range(10):
        bench.send_plant("PLANT_IMU_ACCEL")
        values = {s: 0.0 for s in C.by_name("ECU_DAMPER_CMD").signal_names}
        fid, data = bench.tx_ecu.frame("ECU_DAMPER_CMD", values)
        bench.ecu.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    at_ecu, at_plant = bench.at_ecu.wait_for(20), bench.at_plant.wait_for(20)
    proxy.stop()
    assert len(at_ecu) == 20 and len(at_plant) == 20
    assert [bytes(m.data) for m in at_ecu[::2]] == [bytes(m.data) for m in at_ecu[1::2]]
    rx = Receiver()
    for m in at_plant:
        rx.receive(m.arbitration_id, m.data)
    assert rx.invalid_counts == {"COUNTER_REPEATED": 10}


def test_stop_flushes_delayed_frames(bench: Bench) -> None:
    proxy = bench.proxy(a_to_b=("delay:PLANT_IMU_ACCEL,delay=30",))
    for _ in range(5):
        bench.send_plant("PLANT_IMU_ACCEL")
    time.sleep(0.3)
    assert bench.at_ecu.frames == []
    t0 = time.monotonic()
    proxy.stop()
    assert len(bench.at_ecu.wait_for(5, timeout_s=3.0, quiet_s=0.1)) == 5
    assert time.monotonic() - t0 < 5.0 and proxy.flushed_on_stop == 5


def test_flood_and_spoof_frames_reach_both_sides_and_are_rejected(bench: Bench) -> None:
    proxy = bench.proxy()
    faults = [parse_fault(t) for t in ("flood-unknown,rate=200,start=1", "spoof-command,rate=100,start=1",
                                       "spoof-command,rate=100,mode=data-id,start=1,seed=3")]
    node = FloodNode(bench.bus(bench.hub_b), faults, sim_time=proxy.sim_time).start()
    time.sleep(0.2)
    assert bench.at_ecu.frames == []  # simulated time 0: the windows have not opened
    bench.sync(0, 1.0)
    time.sleep(0.6)
    node.stop()
    bench.at_plant.wait_for(0, quiet_s=0.3)
    proxy.stop()
    counts = node.counters
    assert 60 <= counts["flood-unknown"] <= 160 and 30 <= counts["spoof-command"] <= 160
    for side in (bench.at_ecu, bench.at_plant):
        rx = Receiver()
        msgs = [m for _, m in side.frames if m.arbitration_id != SYNC.frame_id]
        for m in msgs:
            rx.receive(m.arbitration_id, m.data)
        assert rx.invalid_frames == len(msgs) == counts["flood-unknown"] + counts["spoof-command"]
        assert rx.invalid_counts == {"UNKNOWN_ID": counts["flood-unknown"], "BAD_CRC": counts["spoof-command"]}
    report = node.report()
    assert [r["windows"][0]["on_sim_time"] for r in report] == [1.0] * 3


def test_sim_clock_unwraps_the_sync_signal() -> None:
    clock = SimClock()
    assert clock.now() == 0.0
    values = [650.0, 655.0, 0.5, 10.0, 2.0]  # a wrap, then a restarted run
    for v in values:
        clock.observe(SYNC.frame_id, encode(SYNC, {"step": 0, "sim_time": v}, 0))
    assert clock.now() == pytest.approx(655.35 + 2.0)
    bad = bytearray(encode(SYNC, {"step": 0, "sim_time": 1.0}, 1))
    bad[3] ^= 1
    assert clock.observe(SYNC.frame_id, bytes(bad)) is None and clock.sync_frames == len(values)


# ----------------------------------------------------------------------------- the command

def rig(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rig", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120, **kw)  # type: ignore[call-overload]


def test_cli_help_and_list() -> None:
    h = rig("inject", "--help")
    assert h.returncode == 0
    for text in ("KIND[:MESSAGE[.SIGNAL]]", "drop:PLANT_IMU_ACCEL,p=0.5,start=3,stop=6", "freeze-counter",
                 "spoof-command,rate=100"):
        assert text in h.stdout
    listing = rig("inject", "--list")
    assert listing.returncode == 0 and "PLANT_WHEEL_SPEEDS_F" in listing.stdout and "stuck-signal" in listing.stdout


@pytest.mark.parametrize("spec", ["dorp:PLANT_IMU_ACCEL", "drop:NOPE", "stuck-signal:PLANT_IMU_ACCEL.accel_z,p=2"])
def test_cli_bad_spec_is_one_line_exit_2(spec: str) -> None:
    p = rig("inject", "--fault", spec, "--plant-bus-channel", "ws://127.0.0.1:1/", "--ecu-bus-channel",
            "ws://127.0.0.1:2/")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rig inject: error:") and "Traceback" not in p.stderr


def test_cli_proxies_until_sigterm_and_writes_events(bench: Bench, tmp_path: Path) -> None:
    events = tmp_path / "out" / "events.json"
    proc = subprocess.Popen([sys.executable, "-m", "rig", "inject", "--fault", "drop:PLANT_IMU_RATES",
                             "--fault", "flood-unknown,rate=50", "--plant-bus-channel", bench.hub_a.url,
                             "--ecu-bus-channel", bench.hub_b.url, "--events", str(events)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "READY"
        for _ in range(10):
            bench.send_plant("PLANT_IMU_ACCEL")
            bench.send_plant("PLANT_IMU_RATES")
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    msgs = [m for _, m in bench.at_ecu.frames]
    assert len(ids(msgs, "PLANT_IMU_ACCEL")) == 10 and ids(msgs, "PLANT_IMU_RATES") == []
    assert any(decode(m.arbitration_id, m.data, last_counter=None).validity == Validity.UNKNOWN_ID for m in msgs)
    data = json.loads(events.read_text())
    assert [f["where"] for f in data["faults"]] == ["plant->ecu", "flood on ecu"]
    assert data["faults"][0]["counters"]["dropped"] == 10 and data["faults"][1]["counters"]["sent"] > 0
    assert "Traceback" not in err
