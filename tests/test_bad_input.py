"""Bad input: a malformed file or a wrong argument is one line on stderr naming the file, exit code 2.

One data-driven matrix of command lines against broken DBC, ONNX, OpenCRG, parameter and scenario
files and wrong arguments. Every case runs in-process through the command's own ``main(argv)`` (the
same code path as the console, minus the interpreter start), and a handful also run as real
processes to prove the exit code and the absence of a traceback end to end. The ``ecu run`` and
``plant run`` cases name a bus interface that does not exist: a loader that wrongly accepted its
file then fails on the bus with a different message instead of serving forever.
"""

from __future__ import annotations

import importlib
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pycrg
import pytest

from dbc.contract import DBC_PATH, load_contract
from dbc.errors import DbcError, UnknownMessageError
from tests.onnx_factory import linear_model

ROOT = Path(__file__).resolve().parent.parent
MODULES = {"plant": "plant.cli", "ecu": "ecu.cli", "rig": "rig.cli.main", "bus_load": "dbc.bus_load"}
NO_BUS = ("--interface", "no-such-bus")  # a loader that passes bad input fails here, never serves


def _write_files(d: Path) -> None:
    """Every malformed input of the matrix, in one folder."""
    dbc = DBC_PATH.read_text(encoding="cp1252")
    (d / "syntax.dbc").write_text(dbc.replace("BO_ 256 ECU_DAMPER_CMD: 8 ECU", "BO_ 256 ECU_DAMPER_CMD 8 ECU oops",
                                              1), encoding="cp1252")
    (d / "foreign.dbc").write_text('VERSION ""\n\nNS_ :\n\nBS_:\n\nBU_: A B\n\nBO_ 100 FOO: 8 A\n'
                                   ' SG_ speed : 0|16@1+ (0.01,0) [0|655.35] "m/s" B\n')
    (d / "renamed.dbc").write_text(dbc.replace("BO_ 256 ECU_DAMPER_CMD:", "BO_ 256 OTHER_CMD:", 1),
                                   encoding="cp1252")
    (d / "empty.dbc").write_bytes(b"")
    (d / "no_current_rr.dbc").write_text(dbc.replace(" SG_ current_rr ", " SG_ current_rx ", 1), encoding="cp1252")
    (d / "no_yaw.dbc").write_text(dbc.replace(" SG_ yaw_rate ", " SG_ yaw_rat ", 1), encoding="cp1252")

    (d / "random.onnx").write_bytes(np.random.default_rng(0).bytes(512))
    (d / "empty.onnx").write_bytes(b"")
    linear_model(d / "narrow.onnx", np.ones((7, 4)), np.zeros(4), write_names=False)  # 7 inputs, not 12
    linear_model(d / "three.onnx", np.ones((12, 3)), np.zeros(3))  # 3 outputs, not 4
    (d / "nomodels").mkdir()
    for corner in ("fl", "fr"):
        linear_model(d / "halfmodels" / f"{corner}.onnx", np.ones((12, 1)), np.zeros(1))

    (d / "garbage.crg").write_bytes(b"\x00\x01\x02 this is no road \xff\xfe")
    (d / "empty.crg").write_bytes(b"")
    z = np.zeros((60, 5))
    v = np.linspace(-1.0, 1.0, 5)
    pycrg.write(d / "whole.crg", z, 0.1, v, 0.0, fmt="KDBI", mods={})
    data = (d / "whole.crg").read_bytes()
    (d / "truncated.crg").write_bytes(data[: len(data) - 400])
    (d / "whole.crg").unlink()
    # NaN heights: pycrg refuses to write them, so write a marker in ASCII and turn it into
    # OpenCRG's NaN (a field of asterisks) by hand
    for name, cells in (("nan_section.crg", [(5, j) for j in range(5)]), ("nan_inside.crg", [(7, 2)])):
        zz = z.copy()
        for c in cells:
            zz[c] = 4.25
        pycrg.write(d / name, zz, 0.1, v, 0.0, fmt="LDFI", mods={})
        text = (d / name).read_text()
        head, sep, body = text.partition("$$$$")
        (d / name).write_text(head + sep + re.sub(r"4\.25\d*", lambda m: "*" * len(m.group()), body))

    files = {
        # vehicle parameters (plant --params)
        "v_syntax.toml": "[vehicle\nmass_kg = 1",
        "v_unknown.toml": "[vehicle]\nmas_kg = 1963.3\n",
        "v_type.toml": '[vehicle]\nmass_kg = "heavy"\n',
        "v_negative.toml": "[vehicle]\nmass_kg = -1963.3\n",
        "v_nan.toml": "[vehicle]\nspring_front_npm = nan\n",
        "v_extra.toml": "[vehicle]\nmass_kg = 1963.3\n[controller]\nd_min = 1000.0\n",
        "v_damper.toml": "[vehicle.damper]\ncurrent_max_a = -1.0\n",
        # controller parameters (ecu run --params, rig evaluate-comfort --params)
        "c_syntax.toml": "[controller]\nd_min = = 1000\n",
        "c_unknown.toml": "[controller]\nd_mni = 1000.0\n",
        "c_type.toml": '[controller]\nd_min = "soft"\n',
        "c_negative.toml": "[controller]\nd_min = -1000.0\n",
        "c_alpha.toml": "[controller]\nalpha = 2.0\n",
        "c_order.toml": "[controller]\nd_min = 5000.0\nd_max = 3000.0\n",
        "c_table.toml": "controller = 3\n",
        # scenarios (plant simulate --scenario)
        "s_ok.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = 10\nduration_s = 1\n',
        "s_syntax.toml": '[scenario]\nroad = "cleats\n',
        "s_unknown.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = 10\nduration_s = 1\nsped_kmh = 20\n',
        "s_type.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = "fast"\nduration_s = 1\n',
        "s_negative.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = -10\nduration_s = 1\n',
        "s_missing.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = 10\n',
        "s_notable.toml": 'road = "cleats"\n',
        "s_road.toml": '[scenario]\nroad = "moon"\nspeed_kmh = 10\nduration_s = 1\n',
        "s_nocrg.toml": '[scenario]\nroad = "absent.crg"\nspeed_kmh = 10\nduration_s = 1\n',
        "s_steer.toml": '[scenario]\nroad = "cleats"\nspeed_kmh = 10\nduration_s = 1\n[scenario.steering]\n'
                        'kind = "sine"\nfrequency_hz = -0.5\n',
        "s_seed.toml": '[scenario]\nroad = "fatigue"\nspeed_kmh = 10\nduration_s = 1\nseed = 1.5\n',
    }
    for name, text in files.items():
        (d / name).write_text(text)


@pytest.fixture(scope="module")
def bad(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("bad_input")
    _write_files(d)
    return d


SIM = ("simulate", "--speed", "10", "--duration", "1", "--out", "{d}/x.parquet", "--quiet")
ECU = ("run", *NO_BUS, "--model", "none", "--controller", "skyhook-linear")


def case(prog: str, *argv: str, says: tuple[str, ...], id: str):
    return pytest.param(prog, argv, says, id=id)


CASES = [
    # --- DBC (every node and tool takes --dbc) ---
    case("bus_load", "--dbc", "{d}/syntax.dbc", says=("syntax.dbc", "invalid DBC"), id="dbc-syntax"),
    case("bus_load", "--dbc", "{d}/foreign.dbc", says=("foreign.dbc", "GenMsgCycleTime", "missing"),
         id="dbc-not-the-contract"),
    case("bus_load", "--dbc", "{d}/empty.dbc", says=("empty.dbc", "empty"), id="dbc-empty"),
    case("bus_load", "--dbc", "{d}/absent.dbc", says=("absent.dbc", "not found"), id="dbc-missing"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "10", "--dbc", "{d}/no_current_rr.dbc",
         says=("no_current_rr.dbc", "the plant needs signal ECU_DAMPER_CMD.current_rr"), id="dbc-plant-lacks-command"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "10", "--dbc", "{d}/no_yaw.dbc",
         says=("no_yaw.dbc", "the plant has no value for signal", "yaw_rat"), id="dbc-plant-unknown-signal"),
    case("ecu", "run", *NO_BUS, "--dbc", "{d}/no_current_rr.dbc",
         says=("no_current_rr.dbc", "the ECU needs signal ECU_DAMPER_CMD.current_rr"), id="dbc-ecu-lacks-own"),
    case("ecu", "run", *NO_BUS, "--dbc", "{d}/no_yaw.dbc", says=("no_yaw.dbc", "the ECU needs signal yaw_rate"),
         id="dbc-ecu-lacks-input"),
    case("ecu", "run", *NO_BUS, "--dbc", "{d}/syntax.dbc", says=("syntax.dbc", "invalid DBC"), id="dbc-ecu-syntax"),
    case("ecu", "run", *NO_BUS, "--law-bias-time", "x", says=("--law-bias-time", "not a number of seconds"),
         id="args-ecu-law-bias-time-text"),
    case("rig", "decode", "{d}/absent.log", "--dbc", "{d}/foreign.dbc", says=("foreign.dbc", "GenMsgCycleTime"),
         id="dbc-decode"),
    case("rig", "log", *NO_BUS, "--out", "{d}/x.log", "--dbc", "{d}/empty.dbc", says=("empty.dbc", "empty"),
         id="dbc-log"),
    # --- ONNX models ---
    case("ecu", "run", *NO_BUS, "--model", "{d}/random.onnx", says=("random.onnx", "not a loadable ONNX model"),
         id="onnx-random-bytes"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/empty.onnx", says=("empty.onnx", "not a loadable ONNX model"),
         id="onnx-empty"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/narrow.onnx", says=("narrow.onnx", "7 features", "12"),
         id="onnx-wrong-input-shape"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/three.onnx", says=("three.onnx", "output has 3", "expected 4"),
         id="onnx-wrong-output-shape"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/nomodels", says=("nomodels", "'*fl.onnx'", "found 0"),
         id="onnx-folder-without-models"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/halfmodels", says=("halfmodels", "'*rl.onnx'", "found 0"),
         id="onnx-folder-missing-corners"),
    case("ecu", "run", *NO_BUS, "--model", "{d}/absent.onnx", says=("absent.onnx", "not found"),
         id="onnx-missing"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--models", "{d}/random.onnx",
         says=("random.onnx", "not a loadable ONNX model"), id="rig-onnx-random-bytes"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--models", "{d}/nomodels", says=("nomodels", "found 0"),
         id="rig-onnx-folder-without-models"),
    # --- OpenCRG roads ---
    case("plant", *SIM, "--road", "{d}/garbage.crg", says=("garbage.crg", "no data section"), id="crg-garbage"),
    case("plant", *SIM, "--road", "{d}/empty.crg", says=("empty.crg", "cannot load OpenCRG"), id="crg-empty"),
    case("plant", *SIM, "--road", "{d}/truncated.crg", says=("truncated.crg", "not contain enough records"),
         id="crg-truncated"),
    case("plant", *SIM, "--road", "{d}/nan_section.crg", says=("nan_section.crg", "cross section 5",
                                                             "no valid elevation"), id="crg-nan-cross-section"),
    case("plant", *SIM, "--road", "{d}/nan_inside.crg", says=("nan_inside.crg", "NaN between valid values"),
         id="crg-nan-inside"),
    case("plant", *SIM, "--road", "{d}/absent.crg", says=("absent.crg", "cannot load"), id="crg-missing"),
    case("plant", "roads", "plot", "{d}/truncated.crg", "--out", "{d}/x.png", says=("truncated.crg",),
         id="crg-roads-plot"),
    case("plant", "run", *NO_BUS, "--road", "{d}/garbage.crg", "--speed", "10", says=("garbage.crg",),
         id="crg-plant-run"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--road", "{d}/garbage.crg", "--speed", "10",
         "--duration", "1", says=("garbage.crg", "no data section"), id="crg-rig-evaluate-sensor"),
    # --- vehicle parameters ---
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_syntax.toml", says=("v_syntax.toml", "not valid TOML"),
         id="vehicle-toml-syntax"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_unknown.toml", says=("v_unknown.toml", "mas_kg"),
         id="vehicle-unknown-key"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_type.toml",
         says=("v_type.toml", "mass_kg", "finite number"), id="vehicle-wrong-type"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_negative.toml",
         says=("v_negative.toml", "mass_kg", "positive"), id="vehicle-negative-mass"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_nan.toml", says=("v_nan.toml", "spring_front_npm"),
         id="vehicle-nan"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_extra.toml",
         says=("v_extra.toml", "controller", "outside the [vehicle] table"), id="vehicle-extra-table"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/v_damper.toml", says=("v_damper.toml", "current_max_a"),
         id="vehicle-damper-out-of-range"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/absent.toml", says=("absent.toml", "not found"),
         id="vehicle-missing"),
    case("plant", *SIM, "--road", "cleats", "--params", "{d}/nomodels", says=("nomodels", "cannot read"),
         id="vehicle-a-folder"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "10", "--params", "{d}/v_negative.toml",
         says=("v_negative.toml", "mass_kg"), id="vehicle-plant-run"),
    # --- controller parameters ---
    case("ecu", *ECU, "--params", "{d}/c_syntax.toml", says=("c_syntax.toml", "not valid TOML"),
         id="controller-toml-syntax"),
    case("ecu", *ECU, "--params", "{d}/c_unknown.toml", says=("c_unknown.toml", "d_mni", "skyhook-linear"),
         id="controller-unknown-key"),
    case("ecu", *ECU, "--params", "{d}/c_type.toml", says=("c_type.toml", "d_min", "finite number"),
         id="controller-wrong-type"),
    case("ecu", *ECU, "--params", "{d}/c_negative.toml", says=("c_negative.toml", "d_min", "> 0"),
         id="controller-negative"),
    case("ecu", *ECU, "--params", "{d}/c_alpha.toml", says=("c_alpha.toml", "alpha", "0..1"),
         id="controller-alpha-out-of-range"),
    case("ecu", *ECU, "--params", "{d}/c_order.toml", says=("c_order.toml", "d_min <= d_max"),
         id="controller-d-min-above-d-max"),
    case("ecu", *ECU, "--params", "{d}/c_table.toml", says=("c_table.toml", "must be a table"),
         id="controller-not-a-table"),
    case("ecu", *ECU, "--params", "{d}/absent.toml", says=("absent.toml", "not found"), id="controller-missing"),
    case("ecu", *ECU, "--params", "{d}/nomodels", says=("nomodels", "cannot read"), id="controller-a-folder"),
    case("ecu", "run", *NO_BUS, "--model", "none", "--controller", "passive", "--params", "{d}/c_negative.toml",
         says=("c_negative.toml", "d_min", "passive"), id="controller-passive-takes-none"),
    case("rig", "evaluate-comfort", "--out", "{d}/comfort", "--road", "cleats", "--speed", "10", "--systems",
         "passive", "--params", "{d}/c_unknown.toml", says=("c_unknown.toml", "d_mni"), id="controller-rig-comfort"),
    # --- scenario files ---
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_syntax.toml",
         says=("s_syntax.toml", "not valid TOML"), id="scenario-toml-syntax"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_unknown.toml",
         says=("s_unknown.toml", "sped_kmh"), id="scenario-unknown-key"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_type.toml",
         says=("s_type.toml", "speed_kmh", "finite number"), id="scenario-wrong-type"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_negative.toml",
         says=("s_negative.toml", ">= 0"), id="scenario-negative-speed"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_missing.toml",
         says=("s_missing.toml", "duration_s"), id="scenario-missing-key"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_notable.toml",
         says=("s_notable.toml", "[scenario]"), id="scenario-no-table"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_road.toml",
         says=("s_road.toml", "unknown road 'moon'"), id="scenario-unknown-road"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_nocrg.toml",
         says=("s_nocrg.toml", "absent.crg", "not found"), id="scenario-road-file-missing"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_steer.toml",
         says=("s_steer.toml", "frequency"), id="scenario-bad-steering"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_seed.toml",
         says=("s_seed.toml", "seed"), id="scenario-bad-seed"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/absent.toml",
         says=("absent.toml", "not found"), id="scenario-missing"),
    case("plant", "simulate", "--out", "{d}/x.parquet", "--scenario", "{d}/s_ok.toml", "--road", "cleats",
         says=("--scenario", "--road"), id="scenario-and-road"),
    # --- wrong arguments (no file to name: the option is named) ---
    case("plant", "simulate", "--road", "cleats", "--speed", "10", "--out", "x.parquet", "--bogus",
         says=("unrecognized arguments: --bogus",), id="args-plant-unknown-option"),
    case("plant", "simulate", "--road", "cleats", "--speed", "-5", "--out", "x.parquet", says=("--speed", ">= 0"),
         id="args-plant-negative-speed"),
    case("plant", "simulate", "--road", "cleats", "--speed", "10", "--out", "x.parquet", "--damper", "soft",
         says=("--damper", "invalid choice"), id="args-plant-bad-choice"),
    case("plant", "simulate", "--road", "fatigue", "--speed", "10", "--out", "x.parquet", "--seed", "-1",
         says=("--seed", ">= 0"), id="args-plant-negative-seed"),
    case("plant", "simulate", "--out", "x.parquet", "--speed", "10", says=("--road", "--scenario"),
         id="args-plant-no-road"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "-5", says=("--speed", ">= 0"),
         id="args-plant-run-negative-speed"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "10", "--answer-poll-ms", "-1",
         says=("--answer-poll-ms", "0..1000 ms"), id="args-plant-run-negative-poll"),
    case("plant", "run", *NO_BUS, "--road", "cleats", "--speed", "10", "--answer-poll-ms", "soon",
         says=("--answer-poll-ms", "milliseconds"), id="args-plant-run-poll-not-a-number"),
    case("ecu", "run", *NO_BUS, "--controller", "skyhook", says=("--controller", "invalid choice"),
         id="args-ecu-bad-choice"),
    case("ecu", "run", *NO_BUS, "--rate", "0", says=("--rate", "positive"), id="args-ecu-zero-rate"),
    case("ecu", "run", "--modle", "x.onnx", says=("unrecognized arguments: --modle",), id="args-ecu-unknown-option"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--road", "cleats", "--speed", "-5",
         says=("--speed", "positive"), id="args-rig-negative-speed"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--road", "cleats", says=("--road and --speed",),
         id="args-rig-road-without-speed"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--road", "cleats", "--speed", "20", "--duration", "5",
         says=("--duration 5 s is too short", "at least 12 s"), id="args-rig-sensor-duration-5"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--set", "thesis", "--models", "kalman", "--in-loop",
         "comfort", says=("--in-loop needs an ONNX model",), id="args-rig-sensor-kalman-in-loop"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--set", "thesis", "--tuned", "{d}",
         says=("--tuned names the laws of --in-loop",), id="args-rig-sensor-tuned-without-in-loop"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--in-loop", "comfort", says=("--in-loop drives a road set",),
         id="args-rig-sensor-in-loop-without-set"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--set", "thesis", "--in-loop", "comfort", "--tuned",
         "{d}/none", says=("tuned_laws.json: not found", "rig tune"), id="args-rig-sensor-tuned-missing"),
    case("rig", "evaluate-sensor", "--out", "{d}/eval", "--set", "thesis", "--duration", "10",
         says=("--duration 10 s is too short", "at least 12 s"), id="args-rig-sensor-set-duration-10"),
    case("rig", "train", "--corpus", "{d}", "--out", "{d}/m", "--window", "0", says=("--window", "not a positive"),
         id="args-rig-train-window-0"),
    case("rig", "train", "--corpus", "{d}", "--out", "{d}/m", "--model", "gru", "--window", "5",
         says=("--window", "gru carries its own state"), id="args-rig-train-gru-window"),
    case("rig", "evaluate-comfort", "--out", "{d}/comfort", "--speed", "-1", says=("--speed", "positive"),
         id="args-rig-comfort-negative-speed"),
    case("rig", "evaluate-comfort", "--out", "{d}/comfort", "--over-bus", "--sensor-errors", "production",
         says=("--sensor-errors", "in-process only"), id="args-rig-comfort-errors-over-bus"),
    case("rig", "evaluate-comfort", "--out", "{d}/comfort", "--law-bias-time", "-2",
         says=("--law-bias-time", ">= 0"), id="args-rig-comfort-negative-bias-time"),
    case("rig", "evaluate-comfort", "--out", "{d}/comfort", "--sensor-errors", "noisy",
         says=("--sensor-errors", "invalid choice", "production"), id="args-rig-comfort-unknown-errors"),
    case("rig", "frobnicate", says=("invalid choice", "frobnicate"), id="args-rig-unknown-command"),
    case("bus_load", "--bitrate", "0", says=("--bitrate", "positive"), id="args-bus-load-zero-bitrate"),
    case("bus_load", "--rates", "-100", says=("--rates", "positive"), id="args-bus-load-negative-rate"),
    case("rig", "bus", "--port", "99999", says=("--port", "0-65535"), id="args-rig-bus-port-range"),
    case("rig", "campaign", "--out", "{d}/camp", "--only", "nonsense", says=("nonsense", "--list"),
         id="args-rig-campaign-unknown-fault"),
    case("rig", "inject", "--fault", "explode:PLANT_IMU_ACCEL", says=("explode", "valid kinds"),
         id="args-rig-inject-unknown-kind"),
    # the bench passes the road to its plant process: the plant's one line, exit 2
    case("rig", "run", "--road", "{d}/garbage.crg", "--speed", "10", "--duration", "1",
         says=("plant exited with code 2", "garbage.crg"), id="rig-run-crg-garbage"),
]

# the same command lines as real processes: exit code, stderr and no traceback end to end
SUBPROCESS = {"dbc-syntax", "onnx-random-bytes", "crg-garbage", "vehicle-plant-run", "controller-negative",
              "scenario-unknown-key", "rig-onnx-folder-without-models", "args-plant-unknown-option",
              "rig-run-crg-garbage"}


def _argv(argv: tuple[str, ...], d: Path) -> list[str]:
    return [a.replace("{d}", str(d)) for a in argv]


def assert_one_line_error(code: object, stderr: str, says: tuple[str, ...]) -> str:
    assert "Traceback" not in stderr, stderr
    assert code == 2, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].strip(), stderr
    for word in says:
        assert word in lines[0], f"{word!r} not in {lines[0]!r}"
    assert lines[0].isprintable(), lines[0]
    return lines[0]


def run_in_process(prog: str, argv: list[str], capfd: pytest.CaptureFixture[str]) -> tuple[object, str]:
    main = importlib.import_module(MODULES[prog]).main
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}  # the nodes install a stop flag
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    finally:
        for s, handler in saved.items():
            signal.signal(s, handler)
    return code, capfd.readouterr().err


@pytest.mark.parametrize(("prog", "argv", "says"), CASES)
def test_bad_input_is_one_line_and_exit_2(prog: str, argv: tuple[str, ...], says: tuple[str, ...], bad: Path,
                                          capfd: pytest.CaptureFixture[str]) -> None:
    code, err = run_in_process(prog, _argv(argv, bad), capfd)
    assert_one_line_error(code, err, says)
    assert not (bad / "x.parquet").exists()


@pytest.mark.parametrize(("prog", "argv", "says"), [c for c in CASES if c.id in SUBPROCESS])
def test_bad_input_as_a_real_process(prog: str, argv: tuple[str, ...], says: tuple[str, ...], bad: Path) -> None:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.run([sys.executable, "-m", MODULES[prog].removesuffix(".cli"), *_argv(argv, bad)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=120)
    assert_one_line_error(proc.returncode, proc.stderr, says)
    assert proc.stdout == ""


def test_every_subprocess_case_exists() -> None:
    assert {c.id for c in CASES} >= SUBPROCESS


def test_a_dbc_without_a_message_the_nodes_need_names_the_file(bad: Path) -> None:
    contract = load_contract(bad / "renamed.dbc")  # parses and keeps the rules, but ECU_DAMPER_CMD is gone
    with pytest.raises(UnknownMessageError) as info:
        contract.by_name("ECU_DAMPER_CMD")
    assert isinstance(info.value, DbcError)
    assert str(info.value) == "renamed.dbc: no message named 'ECU_DAMPER_CMD'"


def test_the_good_scenario_file_runs(bad: Path, capfd: pytest.CaptureFixture[str]) -> None:
    code, err = run_in_process("plant", ["simulate", "--scenario", str(bad / "s_ok.toml"), "--out",
                                         str(bad / "ok.parquet"), "--quiet"], capfd)
    assert code == 0, err
    from plant.sim_result import read_parquet
    res = read_parquet(bad / "ok.parquet")
    assert len(res) == 100 and res.metadata["road"] == "cleats" and res.metadata["speed_kmh"] == 10.0
