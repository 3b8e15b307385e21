"""Measured road patches drive: placed after the lead-in, repeated mirrored, the car settled at t = 0.

Data-driven over the OpenCRG project's own sample files (curved, banked, sloped, minimal headers,
options and modifiers): every drivable one runs 30 s at 20 km/h; the two grid test files that no
car could drive are refused with one line that says why.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from plant.errors import RoadError
from plant.roads.crg import read_crg, write_crg
from plant.roads.grid import RoadGrid
from plant.roads.placement import Placement, parse_repeat, place_patch
from plant.roads.registry import make_road, road_length_for
from plant.scenario import Scenario
from plant.simulator import Simulator

SAMPLES = Path(__file__).resolve().parents[2] / "shared" / "data" / "opencrg-samples"
SAMPLE_FILES = sorted(SAMPLES.glob("*.crg"))
NOT_DRIVABLE = {"handmade_platform.crg": "grade reaches 50 %", "handmade_vtest.crg": "grade reaches"}
CORNERS = ("fl", "fr", "rl", "rr")


def _offset_patch(u0: float = 730.0, datum: float = 2.1, length: float = 10.0) -> RoadGrid:
    """A measured-looking patch: reference line from u0, absolute elevations, a bump and a cross slope."""
    dx, dy = 0.01, 0.25
    u = np.arange(round(length / dx) + 1) * dx
    v = -1.5 + dy * np.arange(13)
    z = datum + 0.01 * np.sin(2 * np.pi * u / 2.5)[:, None] + 0.004 * v[None, :]
    return RoadGrid("patch", u0, dx, -1.5, dy, z, 0.0, "a 10 m test patch")


def test_patch_is_placed_after_the_lead_in_and_mirrored():
    patch = _offset_patch()
    road = place_patch(patch, 100.0, "auto")
    p = Placement()
    assert road.x0_m == 0.0 and road.x_end_m >= 100.0
    assert road.lead_in_m == pytest.approx(p.lead_in_m + p.ramp_m)
    lead = road.z_m[: round(p.lead_in_m / road.dx_m) + 1]
    assert np.all(lead == 0.0)  # flat at z = 0, not at the survey's 2.1 m
    start = round(road.lead_in_m / road.dx_m)
    body = road.z_m[start:]
    want = patch.z_m - patch.z_m[0].mean()  # the datum removed, everything else kept
    n = patch.nx
    np.testing.assert_allclose(body[:n], want, atol=1e-12)
    np.testing.assert_allclose(body[n - 1: 2 * n - 1], want[::-1], atol=1e-12)  # mirrored: no step at the join
    assert np.max(np.abs(np.diff(road.z_m, axis=0))) < 0.01  # nowhere a step (ramp and joins included)
    assert road.period_m == pytest.approx(2 * patch.length_m)
    assert "datum +2.100 m removed" in road.description and "from u = 730 m" in road.description


def test_repeat_counts_and_off_refuses_with_the_lengths():
    patch = _offset_patch()
    assert place_patch(patch, 40.0, 3).x_end_m == pytest.approx(17.0 + 30.0)  # exactly N copies when enough
    with pytest.raises(RoadError, match=r"10\.00 m long.*needs 83\.00 m"):
        place_patch(patch, 100.0, "off")
    with pytest.raises(RoadError, match=r"3 copies: 30\.00 m"):
        place_patch(patch, 100.0, 3)
    assert parse_repeat("AUTO") == "auto" and parse_repeat("4") == 4
    for bad in ("0", "-2", "many"):
        with pytest.raises(RoadError, match="auto, off or a number"):
            parse_repeat(bad)


def test_coarse_files_are_resampled_exactly_along_u():
    """OpenCRG evaluates its grid bilinearly: resampling at 1 cm keeps the surface."""
    coarse = RoadGrid("coarse", 0.0, 1.0, -1.0, 0.5, np.array([[0.0] * 5, [0.1] * 5, [0.0] * 5]), 0.0, "")
    road = place_patch(coarse, 30.0, "auto")
    start = round(road.lead_in_m / road.dx_m)
    np.testing.assert_allclose(road.z_m[start + 50, 0], 0.05, atol=1e-12)
    assert road.dx_m == pytest.approx(0.01)


def test_own_exported_roads_drive_as_they_are(tmp_path: Path):
    original = make_road("cleats", length_m=road_length_for(20, 10))
    path = write_crg(original, tmp_path / "cleats.crg")
    road = make_road(path, length_m=road_length_for(20, 10))
    assert road.x0_m == original.x0_m and road.nx == original.nx  # not placed again


def test_car_starts_settled_on_an_uneven_start():
    base = make_road("parallel", length_m=60.0)
    x, y = base.x_m, base.y_m
    z = 0.03 + 0.05 * (y[None, :] > 0) + 0.02 * (x[:, None] > 2.5)  # left side up 5 cm, front axle up 2 cm
    road = RoadGrid("uneven", 0.0, base.dx_m, base.y0_m, base.dy_m, z, 0.0, "")
    res = Simulator(road, Scenario(speed_kmh=0.0, duration_s=1.0)).run()
    assert np.max(np.abs(res["az_cog"])) < 1e-6
    assert all(np.all(res[f"tyre_contact_{c}"] == 1.0) for c in CORNERS)
    assert res["roll_angle"][0] > 0.01  # it really stands tilted: left side up


def test_flat_start_is_unchanged():
    road = make_road("cleats", length_m=60.0)
    sim = Simulator(road, Scenario(speed_kmh=20.0, duration_s=1.0))
    state = sim.initial_state()
    assert state[6] == 0.0 and state[8] == 0.0 and state[10] == 0.0 and not np.any(state[12:16])


@pytest.mark.parametrize("path", SAMPLE_FILES, ids=[p.name for p in SAMPLE_FILES])
def test_every_opencrg_sample_loads_and_drives(path: Path):
    read_crg(path)  # every file loads
    if path.name in NOT_DRIVABLE:
        with pytest.raises(RoadError, match=NOT_DRIVABLE[path.name]) as info:
            Simulator(make_road(path, length_m=road_length_for(20, 30)), Scenario(speed_kmh=20, duration_s=30))
        assert "\n" not in str(info.value) and "not drivable" in str(info.value)
        return
    res = Simulator(make_road(path, length_m=road_length_for(20, 30)), Scenario(speed_kmh=20, duration_s=30)).run()
    first = res.window(0.0, 1.0)
    assert np.max(np.abs(first["az_cog"])) < 0.5
    assert all(np.all(first[f"tyre_contact_{c}"] == 1.0) for c in CORNERS)
    assert np.all(np.isfinite(res["az_cog"])) and res["time"][-1] == pytest.approx(30.0)
    assert math.isfinite(res.summary()["az_cog_rms_mps2"])


def test_a_measured_file_with_an_offset_reference_line_drives_from_the_command_line(tmp_path: Path):
    """The file a new user has: 10 m of road from u = 730 m at 2.1 m elevation (plant simulate, end to end)."""
    import subprocess
    import sys

    path = write_crg(_offset_patch(), tmp_path / "survey.crg")
    proc = subprocess.run([sys.executable, "-m", "plant", "simulate", "--road", str(path), "--speed", "20",
                           "--duration", "30", "--out", str(tmp_path / "run.parquet")], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    from plant.sim_result import read_parquet

    res = read_parquet(tmp_path / "run.parquet")
    assert np.max(np.abs(res.window(0.0, 1.0)["az_cog"])) < 0.5
    assert "from u = 730 m" in res.metadata["road_description"]
    refused = subprocess.run([sys.executable, "-m", "plant", "simulate", "--road", str(path), "--speed", "20",
                              "--duration", "30", "--road-repeat", "off", "--out", str(tmp_path / "x.parquet")],
                             capture_output=True, text=True, timeout=300)
    assert refused.returncode == 2 and "10.00 m long" in refused.stderr and "Traceback" not in refused.stderr


def test_endless_lap_on_a_repeated_patch_has_no_step():
    road = make_road(SAMPLES / "handmade_sloped.crg", length_m=road_length_for(20, 60))
    sim = Simulator(road, Scenario(speed_kmh=20, duration_s=60, damper_mode="semi-active"), endless=True)
    geo = sim._geo
    lap_start, lap = geo[4], geo[5]
    assert lap > 0 and lap % road.period_m == pytest.approx(0.0, abs=1e-9)
    i0, i1 = round((lap_start - road.x0_m) / road.dx_m), round((lap_start + lap - road.x0_m) / road.dx_m)
    np.testing.assert_allclose(road.z_m[i1], road.z_m[i0], atol=1e-12)  # the lap closes on itself
    for _ in range(200):
        sim.step()
