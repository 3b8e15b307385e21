"""The map of ``plant run --fmu``: a name the FMU or the DBC lacks is one line naming it, exit code 2.

Every case runs ``plant run`` in-process on a bus interface that does not exist: a map that was
wrongly accepted fails there with another message instead of serving. One case also runs as a real
process, for the exit code and the absence of a traceback end to end.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant.cli import main as plant_main
from plant.fmu.channel_map import FmuMapError, load_map

pytest.importorskip("fmpy")
NO_BUS = ("--interface", "no-such-bus")
GOOD_OUTPUTS = 'accel_z = "accel_z"\n'
GOOD_INPUTS = 'current_fl = "current_fl"\n'


def _map(folder: Path, text: str, name: str = "m.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _main(argv: list[str]) -> int:
    """``plant`` in-process; a usage error found after parsing exits through argparse (SystemExit)."""
    try:
        return plant_main(argv)
    except SystemExit as exc:
        return int(exc.code)


def _run(capsys, *argv: str) -> tuple[int, list[str]]:
    code = _main(["run", *NO_BUS, *argv])
    return code, capsys.readouterr().err.strip().splitlines()


MAPS = [  # (map text, words the one error line must hold)
    (f"[outputs]\naccel_z = \"body_acc\"\n[inputs]\n{GOOD_INPUTS}", ("has no variable body_acc",)),
    (f"[outputs]\naccel_q = \"accel_z\"\n[inputs]\n{GOOD_INPUTS}", ("has no signal accel_q", "suspension.dbc")),
    (f"[outputs]\nstep = \"az_cog\"\n[inputs]\n{GOOD_INPUTS}", ("step", "fills this signal itself")),
    (f"[outputs]\n\"PLANT_IMU_RATES.accel_z\" = \"accel_z\"\n[inputs]\n{GOOD_INPUTS}",
     ("message PLANT_IMU_RATES", "has no signal accel_z")),
    (f"[outputs]\n\"NO_SUCH_MSG.accel_z\" = \"accel_z\"\n[inputs]\n{GOOD_INPUTS}", ("has no message NO_SUCH_MSG",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\ncurrent_fl = \"ECU_DAMPER_CMD.mode\"\n", ("mode is not a damper current",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\ncurrent_fl = \"current_xx\"\n", ("no signal current_xx in ECU_DAMPER_CMD",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\naz_cog = \"current_fl\"\n", ("az_cog is output", "needs an input")),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\nvalve_fl = \"current_fl\"\n", ("has no variable valve_fl",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}[parameters]\nnope = 1\n", ("[parameters] nope",
                                                                                  "no variable nope")),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}[parameters]\nspeed_kmh = \"fast\"\n",
     ("'fast' is not a valid Real",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}[parameters]\naz_cog = 1.0\n", ("az_cog is output",
                                                                                     "not a parameter")),
    (f"[outputs]\naccel_z = {{ variable = \"accel_z\", factor = nan }}\n[inputs]\n{GOOD_INPUTS}",
     ("[outputs] accel_z.factor must be a finite number",)),
    (f"[outputs]\naccel_z = {{ var = \"accel_z\" }}\n[inputs]\n{GOOD_INPUTS}", ("unknown key(s) var",)),
    (f"[outputs]\naccel_z = 3\n[inputs]\n{GOOD_INPUTS}", ("[outputs] accel_z must be a name",)),
    (f"[outputs]\n{GOOD_OUTPUTS}", ("has no [inputs]",)),
    (f"[inputs]\n{GOOD_INPUTS}", ("has no [outputs]",)),
    (f"[output]\n{GOOD_OUTPUTS}", ("unknown table(s) output",)),
    ("[outputs\n", ("not valid TOML",)),
    (f"[fmu]\nfailsafe = 1\n[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}", ("[fmu] has unknown key(s) failsafe",)),
    (f"[fmu]\nfailsafe_current_a = 5.0\n[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}",
     ("failsafe_current_a = 5 A is outside the command's range 0..2.046 A",)),
    (f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}[parameters]\nspeed_kmh = true\n",
     ("True is not a valid Real",)),
]


@pytest.mark.parametrize(("text", "says"), MAPS, ids=[f"map{i}" for i in range(len(MAPS))])
def test_a_bad_map_is_one_line_naming_what_is_wrong(plant_fmu_files, tmp_path: Path, capsys, text, says):
    fmu, _ = plant_fmu_files
    code, err = _run(capsys, "--fmu", str(fmu), "--map", str(_map(tmp_path, text)))
    assert code == 2 and len(err) == 1, err
    assert err[0].startswith("plant: error: ") and all(s in err[0] for s in says), err


def _process(*argv: str) -> subprocess.CompletedProcess:
    """``plant run`` as a process: one that loads the FMU's code (PythonFMU slaves share the interpreter)."""
    return subprocess.run([sys.executable, "-m", "plant", "run", *argv], capture_output=True, text=True, timeout=120)


def test_the_written_map_is_accepted_and_the_run_fails_only_on_the_bus(plant_fmu_files):
    fmu, fmu_map = plant_fmu_files
    out = _process(*NO_BUS, "--fmu", str(fmu), "--map", str(fmu_map), "--fmu-param", "speed_kmh=25")
    err = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(err) == 1 and "no-such-bus" in err[0], err


def test_an_fmu_failing_in_initialisation_is_one_line_with_its_own_reason(plant_fmu_files):
    """The FMU's first error of the failed call is the cause (PythonFMU logs its own echo after it)."""
    fmu, fmu_map = plant_fmu_files
    out = _process("--interface", "virtual", "--fmu", str(fmu), "--map", str(fmu_map), "--fmu-param", "road=cleets")
    err = out.stderr.strip().splitlines()
    assert out.returncode == 2 and "Traceback" not in out.stderr, out.stderr
    assert len(err) == 1 and "exitInitializationMode failed" in err[0] and "cleets" in err[0], err
    assert "cleats" in err[0]  # the road registry's "did you mean", from inside the FMU


def test_a_map_that_leaves_dampers_or_inputs_unfed_is_warned_about(plant_fmu_files, tmp_path: Path):
    from dbc.contract import default_contract
    from plant.fmu.fmu_description import check_map

    fmu, _ = plant_fmu_files
    partial = load_map(_map(tmp_path, f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}"))
    warnings = check_map(fmu, partial, default_contract(), 100.0).warnings
    assert warnings == ("the map feeds no FMU input from current_fr, current_rl, current_rr: those damper "
                        "commands reach nothing",
                        f"the map feeds no value to the FMU inputs current_fr, current_rl, current_rr of "
                        f"{fmu.name}: they stay at the start value")
    full = load_map(_map(tmp_path, "[outputs]\naccel_z = \"accel_z\"\n[inputs]\n"
                         + "".join(f'current_{c} = "current_{c}"\n' for c in ("fl", "fr", "rl", "rr")), "full.toml"))
    assert check_map(fmu, full, default_contract(), 100.0).warnings == ()


def test_an_input_is_kept_as_its_variable_not_its_value_reference(plant_fmu_files, tmp_path: Path):
    """FMI 2.0 numbers each type on its own: a String sharing current_fl's reference must not be taken for it."""
    import zipfile

    from dbc.contract import default_contract
    from plant.fmu.fmu_description import read_description, resolve_map

    fmu, _ = plant_fmu_files
    md = read_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    shared = tmp_path / "shared_vr.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(shared, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text = text.replace(f'name="road" valueReference="{vr["road"]}"',
                                    f'name="road" valueReference="{vr["current_fl"]}"')
                assert f'name="road" valueReference="{vr["current_fl"]}"' in text
                data = text.encode()
            dst.writestr(item, data)
    fmu_map = load_map(_map(tmp_path, f"[outputs]\n{GOOD_OUTPUTS}[inputs]\n{GOOD_INPUTS}"))
    (link,) = resolve_map(fmu_map, read_description(shared), default_contract(), shared.name).inputs
    from plant.vehicle_params import VehicleParams

    assert (link.variable.name, link.variable.type) == ("current_fl", "Real")
    assert float(link.variable.start) == pytest.approx(VehicleParams().passive_equivalent_current_a, abs=1e-12)
    assert (float(link.variable.min), float(link.variable.max)) == (0.3, 1.6)  # the damper's range, declared


def test_the_current_range_is_the_fmu_inputs_through_the_map(plant_fmu_files, tmp_path: Path):
    """The node's commands_outside_limits then counts what the native plant counts (its damper's 0.3..1.6 A)."""
    from dbc.contract import default_contract
    from plant.fmu.fmu_description import current_range_a, read_description, resolve_map
    from plant.vehicle_params import VehicleParams

    fmu, fmu_map = plant_fmu_files
    md = read_description(fmu)
    inputs = resolve_map(load_map(fmu_map), md, default_contract(), fmu.name).inputs
    damper = VehicleParams().damper
    assert current_range_a(inputs, default_contract()) == (damper.current_min_a, damper.current_max_a) == (0.3, 1.6)
    milli = load_map(_map(tmp_path, f"[outputs]\n{GOOD_OUTPUTS}[inputs]\ncurrent_fl = {{ signal = \"current_fl\", "
                                    "factor = 1000.0 }\n"))
    # read as if the FMU took mA: its declared 0.3..1.6 map back to 0.0003..0.0016 A (inside the DBC's range)
    lo, hi = current_range_a(resolve_map(milli, md, default_contract(), fmu.name).inputs, default_contract())
    assert (lo, hi) == pytest.approx((0.0003, 0.0016))


@pytest.mark.parametrize(("argv", "says"), [
    (["--map", "{map}"], ("--road", "--speed", "or --fmu")),
    (["--road", "cleats", "--speed", "10", "--map", "{map}"], ("--map belongs to --fmu",)),
    (["--fmu", "{fmu}"], ("--fmu needs --map",)),
    (["--fmu", "{fmu}", "--map", "{map}", "--road", "cleats", "--payload-kg", "100"],
     ("--road, --payload-kg", "[parameters]")),
    (["--fmu", "{d}/absent.fmu", "--map", "{map}"], ("absent.fmu: file not found",)),
    (["--fmu", "{d}/garbage.fmu", "--map", "{map}"], ("garbage.fmu: not an FMU",)),
    (["--fmu", "{fmu}", "--map", "{d}/absent.toml"], ("absent.toml: file not found",)),
    (["--fmu", "{fmu}", "--map", "{map}", "--fmu-param", "speed_kmh"], ("write NAME=VALUE",)),
    (["--fmu", "{fmu}", "--map", "{map}", "--fmu-param", "seed=1.5"], ("[parameters] seed", "not a valid Integer")),
    (["--fmu", "{fmu}", "--map", "{map}", "--rate", "50"], ("steps by 0.01 s only", "--rate 100, not 50")),
    (["--fmu", "{d}/nobin.fmu", "--map", "{map}"], ("nobin.fmu: no binary for linux64", "it has win64")),
])
def test_bad_fmu_arguments_are_one_line(plant_fmu_files, tmp_path: Path, capsys, argv, says):
    import zipfile

    fmu, fmu_map = plant_fmu_files
    (tmp_path / "garbage.fmu").write_bytes(b"PK\x03\x04 not really a zip")
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(tmp_path / "nobin.fmu", "w") as dst:
        for item in src.infolist():  # the FMU as it would come from a Windows-only exporter
            if not item.filename.startswith("binaries/linux64/"):
                dst.writestr(item, src.read(item))
    code, err = _run(capsys, *(a.format(fmu=fmu, map=fmu_map, d=tmp_path) for a in argv))
    assert code == 2 and len(err) == 1 and all(s in err[0] for s in says), err


def test_as_a_process_a_bad_map_exits_2_without_a_traceback(plant_fmu_files, tmp_path: Path):
    fmu, _ = plant_fmu_files
    bad = _map(tmp_path, f"[outputs]\naccel_z = \"body_acc\"\n[inputs]\n{GOOD_INPUTS}")
    out = subprocess.run([sys.executable, "-m", "plant", "run", *NO_BUS, "--fmu", str(fmu), "--map", str(bad)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.strip().splitlines() == [f"plant: error: {bad}: [outputs] accel_z: the FMU {fmu.name} has no "
                                               "variable body_acc"]


def test_map_entries_keep_message_factor_and_offset(tmp_path: Path):
    m = load_map(_map(tmp_path, "[outputs]\n\"PLANT_IMU_ACCEL.accel_z\" = { variable = \"a\", factor = 2.0, "
                                "offset = -1 }\n[inputs]\ni1 = { signal = \"current_fl\", factor = 1000.0 }\n"))
    (out,), (inp,) = m.outputs, m.inputs
    assert (out.message, out.signal, out.variable, out.factor, out.offset) == ("PLANT_IMU_ACCEL", "accel_z", "a",
                                                                               2.0, -1.0)
    assert (inp.message, inp.signal, inp.variable, inp.factor) == (None, "current_fl", "i1", 1000.0)
    with pytest.raises(FmuMapError, match="names signal accel_z twice"):
        load_map(_map(tmp_path, "[outputs]\naccel_z = \"a\"\n\"PLANT_IMU_ACCEL.accel_z\" = \"b\"\n[inputs]\n"
                                "i = \"current_fl\"\n", "twice.toml"))


@pytest.mark.parametrize(("argv", "content", "says"), [
    (["--currents", "{d}/absent.csv"], None, ("absent.csv: file not found",)),
    (["--currents", "{d}/c.csv"], "a,b\n1,2\n", ("needs columns applied_current_fl",)),
    (["--currents", "{d}/c.csv"], "current_fl,current_fr,current_rl,current_rr\n1,1,x,1\n", ("not a CSV of numbers",)),
    (["--currents", "{d}/c.csv", "--damper", "passive"], "current_fl,current_fr,current_rl,current_rr\n1,1,1,1\n",
     ("drop --damper passive",)),
    (["--currents", "{d}/c.csv", "--duration", "1"], "current_fl,current_fr,current_rl,current_rr\n1,1,1,1\n",
     ("1 rows, 1 s needs 100",)),
    (["--currents", "{d}/c.parquet"], "not parquet", ("not a Parquet file",)),
    (["--currents", "{d}/c.csv", "--rate", "50"], "time,current_fl,current_fr,current_rl,current_rr\n"
     "0.01,1,1,1,1\n0.02,1,1,1,1\n", ("rows are 0.01 s apart (100 Hz)", "--rate 100, not 50")),
])
def test_bad_current_series_are_one_line(tmp_path: Path, capsys, argv, content, says):
    if content is not None:
        (tmp_path / Path(argv[1]).name).write_text(content)
    code = _main(["simulate", "--road", "cleats", "--speed", "20", "--out", str(tmp_path / "o.parquet"),
                  *(a.format(d=tmp_path) for a in argv)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and all(s in err[0] for s in says), err


def test_a_csv_of_currents_replays_like_steps(tmp_path: Path):
    from plant import layout as L
    from plant.roads.registry import make_road, road_length_for
    from plant.scenario import Scenario
    from plant.sim_result import read_parquet
    from plant.simulator import Simulator

    currents = np.linspace(0.2, 1.8, 4 * 120).reshape(120, 4)
    csv = tmp_path / "c.csv"
    np.savetxt(csv, currents, delimiter=",", header="current_fl,current_fr,current_rl,current_rr", comments="")
    assert plant_main(["simulate", "--road", "cleats", "--speed", "20", "--currents", str(csv), "--out",
                       str(tmp_path / "o.parquet"), "--quiet"]) == 0
    out = read_parquet(tmp_path / "o.parquet")
    sim = Simulator(make_road("cleats", length_m=road_length_for(20.0, 1.2)),
                    Scenario(speed_kmh=20.0, duration_s=1.2, damper_mode="semi-active"))
    rows = np.array([sim.step(c) for c in currents])
    assert len(out) == 120
    np.testing.assert_array_equal(np.column_stack([out[c] for c in L.CHANNELS]), rows)


@pytest.mark.parametrize(("argv", "says"), [
    (["--fmu", "{fmu}"], ("--fmu needs --map",)),
    (["--fmu", "{fmu}", "--map", "{map}", "--speed", "20"], ("--speed: with --fmu the FMU is the car",)),
    (["--fmu", "{fmu}", "--map", "{d}/bad.toml"], ("has no variable body_acc",)),
    (["--duration", "2"], ("--road, --speed", "or --fmu")),
])
def test_rig_run_checks_an_fmu_and_its_map_before_starting_anything(plant_fmu_files, tmp_path: Path, capsys,
                                                                   argv, says):
    from rig.cli.main import main as rig_main

    fmu, fmu_map = plant_fmu_files
    _map(tmp_path, f"[outputs]\naccel_z = \"body_acc\"\n[inputs]\n{GOOD_INPUTS}", "bad.toml")
    try:
        code = rig_main(["run", *(a.format(fmu=fmu, map=fmu_map, d=tmp_path) for a in argv)])
    except SystemExit as exc:
        code = int(exc.code)
    out = capsys.readouterr()
    err = out.err.strip().splitlines()
    assert code == 2 and len(err) == 1 and all(s in err[0] for s in says), err
    assert "bench up" not in out.out and "ride:" not in out.out


@pytest.mark.parametrize("doc", ["docs/fmi.md"])
def test_the_documented_map_fits_the_quarter_car_fmu(quarter_cars_fmu, tmp_path: Path, doc: str):
    """The map a user copies from the docs is accepted by the FMU it was written for."""
    import re

    from dbc.contract import default_contract
    from plant.fmu.fmu_plant import check_map

    text = (Path(__file__).resolve().parent.parent / doc).read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    check_map(quarter_cars_fmu, load_map(_map(tmp_path, block)), default_contract())
