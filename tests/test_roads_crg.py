"""OpenCRG export/import: exact round trips, foreign files, and one-line errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pycrg
import pytest

from plant.errors import RoadError
from plant.roads.crg import read_crg, write_crg
from plant.roads.fatigue import FatigueRoad
from plant.roads.grid import RoadGrid
from plant.roads.iso8608 import iso8608_road
from plant.roads.registry import make_road
from plant.roads.synthetic import AngledCorrugations, Cleats, ParallelCorrugations

SHORT_M = 40.0


@pytest.fixture(scope="module")
def synthetic_roads() -> list[RoadGrid]:
    roads = [cls().build(SHORT_M) for cls in (ParallelCorrugations, AngledCorrugations, Cleats, FatigueRoad)]
    return [*roads, iso8608_road("C", SHORT_M)]


def test_round_trip_is_exact_to_float_precision(synthetic_roads: list[RoadGrid], tmp_path: Path):
    for road in synthetic_roads:
        path = write_crg(road, tmp_path / f"{road.name}.crg")
        back = read_crg(path)
        assert back.z_m.shape == road.z_m.shape
        assert (back.x0_m, back.dx_m, back.y0_m, back.dy_m) == pytest.approx(
            (road.x0_m, road.dx_m, road.y0_m, road.dy_m), abs=1e-12
        )
        # OpenCRG keeps elevations in float32: relative error below 1e-7 of the largest height
        assert np.abs(back.z_m - road.z_m).max() <= 1e-7 * np.abs(road.z_m).max() + 1e-12
        assert (back.name, back.description, back.lead_in_m) == (road.name, road.description, road.lead_in_m)
        x = np.linspace(16.0, 39.0, 777)
        for y in (-0.8, 0.0, 0.8):
            np.testing.assert_allclose(
                back.height(x, np.full_like(x, y)), road.height(x, np.full_like(x, y)), atol=1e-8
            )


def test_offset_road_keeps_its_x_position(tmp_path: Path):
    z = np.outer(np.linspace(0.0, 0.01, 301), np.ones(5))
    road = RoadGrid(name="offset", x0_m=100.0, dx_m=0.02, y0_m=-1.0, dy_m=0.5, z_m=z)
    back = read_crg(write_crg(road, tmp_path / "offset.crg"))
    assert back.x0_m == pytest.approx(100.0)
    assert back.lead_in_m == 0.0
    assert back.height(103.0, 0.2) == pytest.approx(road.height(103.0, 0.2), abs=1e-9)


def test_make_road_reads_crg_paths(synthetic_roads: list[RoadGrid], tmp_path: Path):
    path = write_crg(synthetic_roads[0], tmp_path / "p.crg")
    assert make_road(str(path)).z_m.shape == synthetic_roads[0].z_m.shape
    assert make_road(path).name == "parallel"


def test_foreign_file_with_curved_line_nan_borders_and_irregular_v(tmp_path: Path):
    nu, v = 501, np.array([-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0])
    z = np.tile(np.linspace(0.0, 0.05, nu)[:, None], (1, v.size)) + 0.01 * v[None, :]
    z[:50, 0] = np.nan
    z[100:120, -2:] = np.nan
    path = tmp_path / "foreign.crg"
    pycrg.write(path, z, 0.02, v, np.linspace(0.0, 0.2, nu - 1), mods={})  # no modifiers: NaNs stay in the file
    road = read_crg(path)
    assert road.name == "foreign"
    assert road.lead_in_m == 0.0
    assert "curved" in road.description
    assert road.dx_m == pytest.approx(0.02)
    assert road.dy_m == pytest.approx(0.5)
    assert (road.y0_m, road.y_m[-1]) == pytest.approx((-1.5, 2.0))
    assert np.all(np.isfinite(road.z_m))
    # NaN border replaced by the nearest valid value of the same cross section
    assert road.z_m[10, 0] == pytest.approx(z[10, 1], abs=1e-7)
    assert road.z_m[110, -1] == pytest.approx(z[110, -3], abs=1e-7)
    # v = 1.5 lies halfway between the long sections at 1.0 and 2.0
    assert road.height(4.0, 1.5) == pytest.approx(0.5 * (z[200, 5] + z[200, 6]), abs=1e-6)


def _bad_files(tmp_path: Path, good: Path) -> dict[str, Path]:
    garbage = tmp_path / "garbage.crg"
    garbage.write_bytes(np.random.default_rng(3).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    truncated = tmp_path / "truncated.crg"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    empty = tmp_path / "empty.crg"
    empty.write_bytes(b"")
    return {
        "garbage": garbage,
        "truncated": truncated,
        "empty": empty,
        "missing": tmp_path / "missing.crg",
        "directory": tmp_path,
    }


def test_malformed_files_raise_one_line_road_error(
    synthetic_roads: list[RoadGrid], tmp_path: Path, capfd: pytest.CaptureFixture[str]
):
    good = write_crg(synthetic_roads[2], tmp_path / "good.crg")
    for kind, path in _bad_files(tmp_path, good).items():
        with pytest.raises(RoadError) as info:
            read_crg(path)
        message = str(info.value)
        assert str(path) in message, kind
        assert "\n" not in message and message.isprintable(), kind
        assert len(message) < 400, kind
    with pytest.raises(RoadError, match=r"garbage\.crg"):
        make_road(str(tmp_path / "garbage.crg"))
    captured = capfd.readouterr()
    assert captured.err == ""


def test_write_to_unwritable_place_raises_road_error(synthetic_roads: list[RoadGrid], tmp_path: Path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RoadError, match="cannot write"):
        write_crg(synthetic_roads[2], blocker / "sub" / "road.crg")


def test_opencrg_warnings_do_not_reach_stderr(
    synthetic_roads: list[RoadGrid], tmp_path: Path, capfd: pytest.CaptureFixture[str]
):
    good = write_crg(synthetic_roads[2], tmp_path / "good.crg")
    noisy = tmp_path / "noisy.crg"
    noisy.write_bytes(good.read_bytes().replace(b"$ROAD_CRG_MODS", b"unknown header line\n$ROAD_CRG_MODS", 1))
    road = read_crg(noisy)  # OpenCRG warns "ignoring line ..." but loads the data
    np.testing.assert_allclose(road.z_m, synthetic_roads[2].z_m, atol=1e-9)
    assert capfd.readouterr().err == ""
