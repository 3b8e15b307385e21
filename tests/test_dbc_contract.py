"""The DBC file and the contract checks that every node relies on."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dbc.contract import DBC_PATH, default_contract, load_contract
from dbc.errors import DbcError, DbcFileError, UnknownMessageError

C = default_contract()
DBC_TEXT = DBC_PATH.read_text(encoding="cp1252")

# The project vocabulary (DESIGN.md, "Signal names") per sensor message.
SENSOR_SIGNALS = {
    "PLANT_IMU_ACCEL": ("accel_x", "accel_y", "accel_z"),
    "PLANT_IMU_RATES": ("roll_rate", "pitch_rate", "yaw_rate"),
    "PLANT_IMU_ANGLES": ("roll_angle", "pitch_angle", "yaw_angle"),
    "PLANT_STEERING": ("steer_wheel_angle", "steer_wheel_rate"),
    "PLANT_WHEEL_SPEEDS_F": ("wheel_speed_fl", "wheel_speed_fr", "vehicle_speed"),
    "PLANT_WHEEL_SPEEDS_R": ("wheel_speed_rl", "wheel_speed_rr"),
}
# Upper bounds on resolution, an order of magnitude or more below typical automotive sensor
# noise (MEMS IMU ~0.01-0.05 m/s^2 and ~1e-3 rad/s; wheel-speed sensors ~0.05 rad/s).
RESOLUTION_BOUNDS = {
    "accel_x": 0.001, "accel_y": 0.001, "accel_z": 0.001,
    "roll_rate": 1e-4, "pitch_rate": 1e-4, "yaw_rate": 1e-4,
    "roll_angle": 1e-5, "pitch_angle": 1e-5, "yaw_angle": 1e-4,
    "steer_wheel_angle": 0.001, "steer_wheel_rate": 0.001,
    "wheel_speed_fl": 0.005, "wheel_speed_fr": 0.005, "wheel_speed_rl": 0.005, "wheel_speed_rr": 0.005,
    "vehicle_speed": 0.001,
}
VS_INPUTS = ("steer_wheel_angle", "steer_wheel_rate", "accel_z", "roll_angle", "roll_rate", "pitch_angle",
             "pitch_rate", "yaw_rate", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")


def test_file_loads_with_strict_checks() -> None:
    assert C.path == DBC_PATH
    assert len(C) == 12
    assert C.bitrate == 500_000
    assert set(C.nodes) == {"PLANT", "ECU", "RIG"}


@pytest.mark.parametrize("spec", C.messages, ids=lambda m: m.name)
def test_every_message_follows_the_frame_rules(spec) -> None:
    msg = spec.db_message
    assert spec.length == 8 and not msg.is_extended_frame and not msg.is_fd
    crc, counter = msg.get_signal_by_name("crc"), msg.get_signal_by_name("counter")
    assert (crc.start, crc.length, crc.byte_order, crc.is_signed) == (0, 8, "little_endian", False)
    assert (counter.start, counter.length, counter.byte_order, counter.is_signed) == (8, 4, "little_endian", False)
    assert spec.counter_modulus == 16
    assert spec.cycle_time_s == pytest.approx(0.010)
    assert msg.cycle_time == 10
    assert spec.sender in {"PLANT", "ECU", "RIG"}
    assert "crc" not in spec.signal_names and "counter" not in spec.signal_names
    for s in msg.signals:
        if s.name not in ("crc", "counter"):
            assert s.byte_order == "little_endian" and s.start >= 12, s.name
        assert s.comment and "resolution" in s.comment and "unit" in s.comment, s.name


def test_data_id_bases_are_distinct_multiples_of_16() -> None:
    bases = [m.data_id_base for m in C]
    assert len(set(bases)) == len(bases)
    assert all(b % 16 == 0 and 0 <= b <= 255 for b in bases)
    ids = [m.data_id(c) for m in C for c in range(16)]
    assert len(set(ids)) == len(ids)


def test_bench_only_messages() -> None:
    assert {m.name for m in C.bench_only} == {"RIG_STEP_SYNC", "RIG_PLANT_TRUTH_1", "RIG_PLANT_TRUTH_2"}


def test_lookups_and_senders() -> None:
    assert C.by_name("ECU_DAMPER_CMD").frame_id == 0x100
    assert C.by_frame_id(0x110).name == "PLANT_IMU_ACCEL"
    assert C.find(0x7FF) is None
    with pytest.raises(UnknownMessageError):
        C.by_name("NOPE")
    with pytest.raises(DbcError):
        C.by_frame_id(0x7FF)
    assert {m.name for m in C.messages_from("ECU")} == {"ECU_DAMPER_CMD", "ECU_STATUS", "ECU_VS_ESTIMATES"}
    assert C.messages_from("RIG") == ()
    plant = {m.name for m in C.messages_from("PLANT")}
    assert set(SENSOR_SIGNALS) <= plant and "RIG_STEP_SYNC" in plant


def test_sensor_signal_names_are_the_project_vocabulary() -> None:
    for name, signals in SENSOR_SIGNALS.items():
        assert C.by_name(name).signal_names == signals
    on_bus = {s for m in C.messages_from("PLANT") if not m.bench_only for s in m.signal_names}
    assert set(VS_INPUTS) <= on_bus


def test_sensor_resolution_is_far_below_sensor_noise() -> None:
    for name in SENSOR_SIGNALS:
        for sig in C.by_name(name).signals:
            assert sig.resolution <= RESOLUTION_BOUNDS[sig.name] * (1 + 1e-9), sig.name


def test_other_message_layouts() -> None:
    cmd = C.by_name("ECU_DAMPER_CMD")
    assert cmd.signal_names == ("mode", "current_fl", "current_fr", "current_rl", "current_rr", "step_echo")
    assert cmd.signal("current_fl").maximum == 2.046 and cmd.signal("current_fl").minimum == 0.0
    assert dict(cmd.signal("mode").choices) == {0: "current", 1: "failsafe", 2: "passive_equivalent", 3: "reserved"}
    status = C.by_name("ECU_STATUS")
    assert dict(status.signal("state").choices) == {0: "INIT", 1: "ACTIVE", 2: "DEGRADED", 3: "FAILSAFE"}
    assert status.signal("cycle_time_max").unit == "us"
    assert C.by_name("RIG_PLANT_TRUTH_1").signal_names == ("zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr")
    assert C.by_name("RIG_STEP_SYNC").signal("step").raw_max == 2**32 - 1
    assert C.by_name("PLANT_IMU_ANGLES").limits["yaw_angle"] == (-3.1416, 3.1416, 0.0001)


def test_cantools_dump_works() -> None:
    result = subprocess.run([sys.executable, "-m", "cantools", "dump", str(DBC_PATH)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "ECU_DAMPER_CMD" in result.stdout and "RIG_PLANT_TRUTH_2" in result.stdout


_STEERING_E2E = ' SG_ crc : 0|8@1+ (1,0) [0|255] "" ECU,RIG\n SG_ counter : 8|4@1+ (1,0) [0|15] "" ECU,RIG\n SG_ steer'
_ACCEL_COUNTER = ' SG_ counter : 8|4@1+ (1,0) [0|15] "" ECU,RIG\n SG_ accel_x'

# case: (text replacements, expected words of the error)
BROKEN: dict[str, tuple[list[tuple[str, str]], str]] = {
    "syntax": ([("BO_ 256 ECU_DAMPER_CMD: 8 ECU", "BO_ 256 ECU_DAMPER_CMD 8 ECU")], "Invalid syntax"),
    "missing_cycle_time": ([('BA_ "GenMsgCycleTime" BO_ 272 10;\n', "")], "GenMsgCycleTime is not set"),
    "missing_data_id": ([('BA_ "E2EDataIDBase" BO_ 273 48;\n', "")], "E2EDataIDBase is not set"),
    "missing_definition": ([('BA_DEF_ BO_  "BenchOnly" INT 0 1;\n', ""), ('BA_DEF_DEF_  "BenchOnly" 0;\n', "")]
                           + [(f'BA_ "BenchOnly" BO_ {i} {b};\n', "") for i, b in
                              [(80, 1), (256, 0), (272, 0), (273, 0), (274, 0), (288, 0), (304, 0), (305, 0),
                               (512, 0), (528, 0), (768, 1), (769, 1)]], "'BenchOnly' is missing"),
    "crc_moved": ([(_STEERING_E2E, _STEERING_E2E.replace("crc : 0|8", "crc : 48|8"))],
                  "PLANT_STEERING: E2E signal 'crc'"),
    "counter_missing": ([(_ACCEL_COUNTER, " SG_ accel_x")], "lacks the E2E signal 'counter'"),
    "short_frame": ([("PLANT_WHEEL_SPEEDS_R: 8 PLANT", "PLANT_WHEEL_SPEEDS_R: 7 PLANT")], "length 7"),
    "data_id_overlap": ([('"E2EDataIDBase" BO_ 274 64;', '"E2EDataIDBase" BO_ 274 56;')], "overlap"),
    "overlapping_signals": ([("current_fr : 26|10@1+", "current_fr : 24|10@1+")], "overlapping"),
    "range_not_representable": ([("[0|2.046]", "[0|3]")], "not representable"),
    "no_baudrate": ([('BA_ "Baudrate" 500000;\n', ""),
                     ('BA_DEF_DEF_  "Baudrate" 500000;', 'BA_DEF_DEF_  "Baudrate" 0;')], "Baudrate is missing"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_malformed_dbc_gives_one_line_dbc_error(case: str, tmp_path: Path) -> None:
    replacements, reason = BROKEN[case]
    text = DBC_TEXT
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / f"broken_{case}.dbc"
    path.write_text(text, encoding="cp1252")
    with pytest.raises(DbcError) as info:
        load_contract(path)
    assert isinstance(info.value, DbcFileError)
    message = str(info.value)
    assert path.name in message and "\n" not in message
    assert reason in message


def test_missing_file_gives_dbc_error(tmp_path: Path) -> None:
    with pytest.raises(DbcError, match=r"absent\.dbc"):
        load_contract(tmp_path / "absent.dbc")


def test_unmodified_copy_loads(tmp_path: Path) -> None:
    path = tmp_path / "copy.dbc"
    path.write_text(DBC_TEXT, encoding="cp1252")
    assert load_contract(path).messages == C.messages
