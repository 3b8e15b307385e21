"""The thesis test roads, the registry and the height-map plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from plant.errors import RoadError
from plant.roads.fatigue import FatigueRoad
from plant.roads.iso8608 import iso8608_sigma_m
from plant.roads.plot import plot_height_map
from plant.roads.registry import ROAD_NAMES, make_road
from plant.roads.synthetic import AngledCorrugations, Cleats, ParallelCorrugations

LENGTH_M = 100.0
TRACK_Y_M = 0.8


def _track(road, y_m: float) -> np.ndarray:
    return road.z_m[:, round((y_m - road.y0_m) / road.dy_m)]


def _full_ridges(profile: np.ndarray, height_m: float) -> np.ndarray:
    peaks, _ = scipy.signal.find_peaks(profile, height=height_m - 1e-6)
    return peaks


def test_common_grid_layout():
    for name in ("parallel", "angled", "cleats", "fatigue"):
        road = make_road(name, length_m=40.0)
        assert road.name == name
        assert (road.dx_m, road.dy_m, road.y0_m, road.ny, road.x0_m) == (0.01, 0.05, -2.0, 81, 0.0)
        assert road.y_m[-1] == pytest.approx(2.0)
        assert road.x_end_m == pytest.approx(40.0)
        assert road.lead_in_m == 15.0
        lead = road.x_m <= road.lead_in_m
        assert np.all(road.z_m[lead] == 0.0), name
        assert road.description


def _full_ridge_indices(params) -> range:
    """Indices k of the ridges (start s = k spacing) that crest past the taper and lie wholly on the road."""
    first = int(np.ceil((params.taper_m - 0.5 * params.ridge_length_m) / params.spacing_m - 1e-9))
    last = int(np.floor((LENGTH_M - params.lead_in_m - params.ridge_length_m) / params.spacing_m + 1e-9))
    return range(first, last + 1)


def test_parallel_ridge_height_count_and_uniform_width():
    params = ParallelCorrugations()
    road = params.build(LENGTH_M)
    assert road.z_m.max() == pytest.approx(params.height_m, abs=1e-9)
    assert road.z_m.min() >= 0.0
    profile = _track(road, 0.0)
    peaks = _full_ridges(profile, params.height_m)
    # ridges start every spacing_m after the lead-in; those cresting past the taper are full height
    ridges = _full_ridge_indices(params)
    assert peaks.size == len(ridges) > 10
    np.testing.assert_allclose(np.diff(road.x_m[peaks]), params.spacing_m, atol=1e-9)
    first_crest_m = params.lead_in_m + ridges[0] * params.spacing_m + 0.5 * params.ridge_length_m
    assert road.x_m[peaks[0]] == pytest.approx(first_crest_m, abs=1e-9)
    # the ridges run straight across: every column is the same
    assert np.abs(road.z_m - road.z_m[:, :1]).max() == 0.0
    # a ridge of base ridge_length_m every spacing_m: that fraction of the profile after the taper is raised
    after = road.x_m >= params.lead_in_m + params.taper_m
    assert np.mean(profile[after] > 0) == pytest.approx(params.ridge_length_m / params.spacing_m, abs=0.01)


def test_angled_left_and_right_tracks_differ_parallel_do_not():
    params = AngledCorrugations()
    angled = params.build(LENGTH_M)
    parallel_params = ParallelCorrugations(
        height_m=params.height_m, ridge_length_m=params.ridge_length_m, spacing_m=params.spacing_m
    )
    parallel = parallel_params.build(LENGTH_M)
    after = angled.x_m > params.lead_in_m + params.taper_m
    diff_angled = _track(angled, TRACK_Y_M)[after] - _track(angled, -TRACK_Y_M)[after]
    diff_parallel = _track(parallel, TRACK_Y_M)[after] - _track(parallel, -TRACK_Y_M)[after]
    assert np.abs(diff_parallel).max() == 0.0
    # the tracks differ at least half as much as two unrelated ridge trains would (RMS sqrt(2) std)
    uncorrelated_rms = np.sqrt(2.0) * np.std(_track(parallel, TRACK_Y_M)[after])
    assert np.sqrt(np.mean(diff_angled**2)) > 0.5 * uncorrelated_rms
    assert angled.z_m.max() == pytest.approx(params.height_m, abs=1e-6)
    # same ridges as the parallel road at the centre line (y = 0: the angle has no effect there)
    centre = _track(angled, 0.0)
    np.testing.assert_array_equal(centre, _track(parallel, 0.0))
    assert _full_ridges(centre, params.height_m).size == len(_full_ridge_indices(params))


def test_angled_ridge_offset_follows_beta():
    params = AngledCorrugations()
    road = params.build(LENGTH_M)
    # a quarter angle period after the lead-in beta is at +beta_max (ridges leaning)
    s = 0.25 * params.angle_period_m
    beta = params.beta_rad(np.array(s))
    assert float(beta) == pytest.approx(np.radians(params.beta_max_deg))
    # ridge crest where (s - y tan beta) / spacing = k + crest phase (crest at ridge_length / 2)
    crest_phase = 0.5 * params.ridge_length_m / params.spacing_m
    crests = []
    for y in (-TRACK_Y_M, TRACK_Y_M):
        # a window two spacings long always holds a full ridge
        window = np.abs(road.x_m - (params.lead_in_m + s)) < params.spacing_m
        profile = _track(road, y)[window]
        assert profile.max() == pytest.approx(params.height_m, abs=1e-4)
        crest_x = road.x_m[window][np.argmax(profile)]
        crest_s = crest_x - params.lead_in_m
        phase = (crest_s - y * np.tan(params.beta_rad(np.array(crest_s)))) / params.spacing_m
        assert phase - np.floor(phase) == pytest.approx(crest_phase, abs=0.01)
        crests.append(crest_s)
    # the left track meets the ridge later than the right: 2 y tan(beta) later, modulo the spacing
    lag = np.mod(crests[1] - crests[0], params.spacing_m)
    expected_lag = np.mod(2.0 * TRACK_Y_M * np.tan(float(beta)), params.spacing_m)
    assert lag == pytest.approx(expected_lag, abs=3 * params.dx_m)


def test_cleats_height_shape_and_spacing():
    params = Cleats()
    road = params.build(LENGTH_M)
    profile = _track(road, 0.0)
    h, r, t = params.height_m, params.ramp_length_m, params.top_length_m
    base = 2.0 * r + t
    assert road.z_m.max() == pytest.approx(h, abs=1e-9)
    tops = profile > h - 1e-6
    starts = road.x_m[1:][np.diff(tops.astype(int)) == 1]
    np.testing.assert_allclose(np.diff(starts), params.spacing_m, atol=params.dx_m + 1e-3)
    # cleats whose top lies past the taper and which lie wholly on the road
    first = int(np.ceil((params.taper_m - r) / params.spacing_m - 1e-9))
    last = int(np.floor((LENGTH_M - params.lead_in_m - base) / params.spacing_m + 1e-9))
    assert starts.size == last - first + 1 > 10
    assert starts[0] == pytest.approx(params.lead_in_m + first * params.spacing_m + r, abs=params.dx_m + 1e-9)
    # each full cleat: ramp + top + ramp raised, the top flat over top_length_m, at dx_m sampling
    after = road.x_m >= params.lead_in_m + params.taper_m
    raised_per_cleat = np.count_nonzero(profile[after] > 1e-9) / starts.size
    assert raised_per_cleat == pytest.approx(base / params.dx_m - 1.0, abs=1.0)
    top_per_cleat = np.count_nonzero(tops) / starts.size
    assert top_per_cleat == pytest.approx(t / params.dx_m + 1.0, abs=1.0)
    assert np.abs(road.z_m - road.z_m[:, :1]).max() == 0.0


def test_fatigue_road_is_rough_and_seeded():
    params = FatigueRoad()
    road = params.build(250.0)
    after = road.x_m >= params.lead_in_m + params.taper_m
    rms = float(np.sqrt(np.mean(_track(road, TRACK_Y_M)[after] ** 2)))
    sigma_iso = iso8608_sigma_m(params.gd_n0_m3)  # band RMS of the ISO 8608 layer
    cobble_rms = params.block_amplitude_m / np.sqrt(3.0)  # uniform +-block_amplitude_m
    # bound: at least the ISO RMS less 10 %, and the cobbles add to it
    assert rms > 0.9 * sigma_iso
    assert rms == pytest.approx(np.hypot(sigma_iso, cobble_rms), rel=0.1)
    # the cobblestone layer adds short-wave roughness. RMS height step over 5 cm (every lag): one in
    # block_length / 5 cm steps crosses a block edge, whose height jump has variance 2 a^2 / 3; an edge
    # rounded by a gaussian of std sr takes 2 sr / sqrt(pi) off the 5 cm over which it counts.
    smooth = params.roughness().build(250.0)
    lag = round(0.05 / params.dx_m)

    def step_rms(z: np.ndarray) -> float:
        return float(np.sqrt(np.mean((z[lag:] - z[:-lag]) ** 2)))

    step_fatigue = step_rms(_track(road, TRACK_Y_M)[after])
    step_iso = step_rms(_track(smooth, TRACK_Y_M)[after])
    sr = 0.5 * params.edge_rounding_m
    edge_fraction = (lag * params.dx_m - 2.0 * sr / np.sqrt(np.pi)) / params.block_length_m
    step_cobble = np.sqrt(2.0 * params.block_amplitude_m**2 / 3.0 * edge_fraction)
    assert step_fatigue == pytest.approx(np.hypot(step_iso, step_cobble), rel=0.1)
    assert step_rms(_track(road, TRACK_Y_M)[after] - _track(smooth, TRACK_Y_M)[after]) == pytest.approx(
        step_cobble, rel=0.1
    )
    assert np.sqrt(np.mean((road.z_m - smooth.z_m)[after] ** 2)) == pytest.approx(cobble_rms, rel=0.15)
    cobbles = params.cobblestones(road.x_m, road.y_m)
    assert np.abs(cobbles).max() <= params.block_amplitude_m + 1e-12
    assert float(np.std(cobbles)) == pytest.approx(cobble_rms, rel=0.15)
    again = FatigueRoad().build(250.0)
    other = FatigueRoad(seed=1).build(250.0)
    np.testing.assert_array_equal(road.z_m, again.z_m)
    assert np.abs(road.z_m - other.z_m).max() > 0.005
    np.testing.assert_array_equal(make_road("fatigue", length_m=250.0, seed=1).z_m, other.z_m)


def test_bad_geometry_raises_road_error():
    with pytest.raises(RoadError, match="ridge_length_m"):
        ParallelCorrugations(ridge_length_m=3.0)
    with pytest.raises(RoadError, match="fold"):
        AngledCorrugations(beta_max_deg=55.0, angle_period_m=5.0)
    with pytest.raises(RoadError, match="spacing_m"):
        Cleats(spacing_m=0.05)
    with pytest.raises(RoadError, match="lead-in"):
        Cleats().build(16.0)


def test_registry_names_and_errors():
    expected = ("parallel", "angled", "cleats", "fatigue", *(f"iso8608-{c}" for c in "ABCDEFGH"))
    assert ROAD_NAMES[:len(expected)] == expected  # the thesis roads and ISO classes first, then the other families
    assert set(ROAD_NAMES[len(expected):]) == {"iso8608", "waves", "corrugations", "bump", "pothole", "mixed"}
    assert make_road("ISO8608-c", length_m=50.0).name == "iso8608-C"
    with pytest.raises(RoadError) as info:
        make_road("bumpy")
    message = str(info.value)
    assert "\n" not in message
    assert all(name in message for name in ROAD_NAMES)
    for bad in (0.0, -5.0, float("nan"), "long"):
        with pytest.raises(RoadError, match="length_m"):
            make_road("parallel", length_m=bad)
    with pytest.raises(RoadError, match=r"nothing\.crg"):
        make_road("nothing.crg")


def test_plot_height_map_writes_png(tmp_path: Path):
    road = make_road("angled", length_m=60.0)
    path = plot_height_map(road, tmp_path / "angled.png")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 20_000
    plot_height_map(road, tmp_path / "window.png", x_range_m=(20.0, 25.0))
    assert (tmp_path / "window.png").stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["angled.png", "window.png"]  # no temporary left over
    with pytest.raises(RoadError, match="plot range"):
        plot_height_map(road, tmp_path / "none.png", x_range_m=(100.0, 120.0))
