"""The dashboard's state from frames, frame by frame (no socket, no browser), and its running a_w."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from dbc.bus_load import frame_bits
from dbc.codec import Transmitter
from dbc.contract import default_contract
from ecu.calibration import EcuCalibration
from ecu.status_flags import EcuState, Fault
from plant.roads.registry import make_road
from plant.scenario import Scenario
from plant.simulator import Simulator
from rig.comfort.causal_weighting import RunningWeightedRms, weighting_sos
from rig.comfort.metrics import comfort_metrics, weighting_response
from rig.dashboard.live_state import LiveState

CONTRACT = default_contract()


def _frame(tx: Transmitter, name: str, **values: float) -> tuple[int, bytes]:
    spec = CONTRACT.by_name(name)
    full = {s: values.get(s, max(spec.signal(s).minimum, min(0.0, spec.signal(s).maximum))) for s in spec.signal_names}
    return tx.frame(name, full)


def test_series_timelines_applied_currents_and_counters_from_frames() -> None:
    state, tx = LiveState(CONTRACT, window_s=10.0), Transmitter(CONTRACT)
    dt = 1.0 / CONTRACT.cycle_rate_hz
    for k in range(300):
        t = 100.0 + k * dt  # any origin: the state counts from its first frame
        failsafe = 100 <= k < 150
        state.feed(t, *_frame(tx, "RIG_PLANT_TRUTH_2", az_cog=0.5, damper_failsafe=float(failsafe)))
        state.feed(t, *_frame(tx, "ECU_DAMPER_CMD", current_fl=2.0, current_fr=0.1, current_rl=1.0, current_rr=0.5))
        faults = float(Fault.CRC) if 200 <= k < 220 else 0.0
        st = float(EcuState.DEGRADED) if 200 <= k < 240 else float(EcuState.ACTIVE)
        state.feed(t, *_frame(tx, "ECU_STATUS", state=st, fault_flags=faults))
    d = state.delta({})
    t_cmd, fl = d["series"]["current_fl"]
    assert len(t_cmd) == 300 and t_cmd[0] == 0.0 and t_cmd[-1] == pytest.approx(299 * dt)
    assert fl[0] == pytest.approx(2.0, abs=0.01)  # as commanded (the DBC field reaches 2 A; the damper 1.6 A)
    _, applied_fl = d["series"]["applied_current_fl"]
    _, applied_fr = d["series"]["applied_current_fr"]
    fs_current = EcuCalibration().failsafe_current_a
    assert applied_fl[50] == pytest.approx(1.6, abs=0.01) and applied_fr[50] == pytest.approx(0.3)  # clipped
    assert applied_fl[120] == pytest.approx(fs_current) and applied_fr[120] == pytest.approx(fs_current)
    names = [seg[2] for seg in d["state"]]
    assert names == ["ACTIVE", "DEGRADED", "ACTIVE"]
    assert d["state"][1][0] == pytest.approx(200 * dt) and d["state"][2][0] == pytest.approx(240 * dt)
    assert d["fault_cycles"] == {"CRC": 20}
    crc = d["faults"]["CRC"]
    assert len(crc) == 1 and crc[0][0] == pytest.approx(200 * dt) and crc[0][1] == pytest.approx(220 * dt)
    assert d["counters"]["frames"] == 900 and d["counters"]["invalid"] == {}
    assert d["comfort"]["source"] == "az_cog" and d["comfort"]["rms"] == pytest.approx(0.5, abs=1e-3)


def test_delta_gives_each_client_only_what_is_new() -> None:
    state, tx = LiveState(CONTRACT), Transmitter(CONTRACT)
    seen: dict[str, int] = {}
    for k in range(5):
        state.feed(k * 0.01, *_frame(tx, "PLANT_IMU_ACCEL", accel_z=9.81 + k * 0.01))
    assert len(state.delta(seen)["series"]["accel_z"][0]) == 5
    assert state.delta(seen)["series"] == {}
    state.feed(0.05, *_frame(tx, "PLANT_IMU_ACCEL", accel_z=9.0))
    new = state.delta(seen)["series"]["accel_z"]
    assert new[1] == [pytest.approx(9.0, abs=1e-3)] and len(state.delta({})["series"]["accel_z"][0]) == 6


def test_invalid_frames_are_counted_by_reason_and_not_plotted() -> None:
    state, tx = LiveState(CONTRACT), Transmitter(CONTRACT)
    frame_id, data = _frame(tx, "PLANT_IMU_ACCEL", accel_z=1.0)
    state.feed(0.0, frame_id, bytes([data[0] ^ 0xFF]) + data[1:])  # CRC broken
    state.feed(0.01, 0x7FF, bytes(8))  # an ID the DBC lacks
    state.feed(0.02, frame_id, data[:5])  # too short
    state.feed(0.03, 0, b"", error=True)
    c = state.delta({})["counters"]
    assert c["invalid"] == {"BAD_CRC": 1, "UNKNOWN_ID": 1, "BAD_LENGTH": 1} and c["error_frames"] == 1
    assert "accel_z" not in state.series and c["frames"] == 4


def test_bus_load_is_the_last_seconds_bits_over_the_bitrate() -> None:
    state, tx = LiveState(CONTRACT), Transmitter(CONTRACT)
    n = 400
    for k in range(2 * n):  # 400 frames a second for 2 s
        state.feed(k / n, *_frame(tx, "PLANT_IMU_ACCEL"))
    expected = (n + 1) * frame_bits(8) / CONTRACT.bitrate  # the window holds [t - 1 s, t]
    assert state.bus_load == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize(("fs", "f_max", "tol"), [(100.0, 12.5, 0.01), (500.0, 25.0, 0.005)])
def test_causal_wk_matches_the_exact_weighting(fs: float, f_max: float, tol: float) -> None:
    f = np.geomspace(0.2, f_max, 40)
    _, h = signal.sosfreqz(weighting_sos(fs), worN=2 * np.pi * f / fs)
    assert np.max(np.abs(np.abs(h) / np.abs(weighting_response(f)) - 1.0)) < tol


def test_running_a_w_of_a_plant_record_is_close_to_the_evaluations() -> None:
    sim = Simulator(make_road("cleats", length_m=200.0), Scenario(speed_kmh=20.0, duration_s=30.0))
    az = np.asarray(sim.run()["az_cog"])
    running = RunningWeightedRms(100.0)
    for chunk in np.array_split(az, 97):  # as frames arrive, in uneven pieces
        running.add(chunk)
    exact = comfort_metrics(az, 100.0)
    assert running.rms == pytest.approx(exact.az_rms, rel=1e-12)
    assert running.a_w == pytest.approx(exact.a_w, rel=0.03)
