"""ISO 8608 random roads: RMS, PSD level, left/right coherence, determinism, errors."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
import scipy.signal

from plant.errors import RoadError
from plant.roads.iso8608 import (
    ISO8608_CLASSES,
    Iso8608Road,
    iso8608_class_gd,
    iso8608_gd,
    iso8608_road,
    iso8608_sigma_m,
    profile_psd,
)
from plant.roads.registry import make_road

LONG_M = 2000.0  # long enough for Welch segments of 164 m with ~20 averages


def _profile(letter: str, length_m: float = LONG_M, seed: int = 8608) -> tuple[Iso8608Road, np.ndarray, np.ndarray]:
    params = Iso8608Road(gd_n0_m3=iso8608_class_gd(letter), seed=seed)
    x, left, right = params.tracks(length_m)
    after = x >= params.lead_in_m + params.taper_m
    return params, left[after], right[after]


def test_class_table_is_the_spatial_frequency_form():
    expected = {"A": 16, "B": 64, "C": 256, "D": 1024, "E": 4096, "F": 16384, "G": 65536, "H": 262144}
    assert list(ISO8608_CLASSES) == list(expected)
    for letter, gd_micro in expected.items():
        assert ISO8608_CLASSES[letter] == pytest.approx(gd_micro * 1e-6, rel=1e-12)
        assert iso8608_class_gd(letter.lower()) == ISO8608_CLASSES[letter]


@pytest.mark.parametrize(("letter", "sigma_mm"), [("A", 3.81), ("B", 7.61), ("C", 15.2), ("D", 30.4)])
def test_sigma_formula(letter: str, sigma_mm: float):
    assert iso8608_sigma_m(iso8608_class_gd(letter), 0.011, 2.83) * 1e3 == pytest.approx(sigma_mm, abs=0.01 * sigma_mm)


@pytest.mark.parametrize("letter", ["A", "C", "E"])
@pytest.mark.parametrize("length_m", [250.0, 500.0])
def test_track_rms_matches_sigma(letter: str, length_m: float):
    params, left, right = _profile(letter, length_m)
    for track in (left, right):
        rms = float(np.sqrt(np.mean(track**2)))
        assert rms == pytest.approx(params.sigma_m, rel=0.05)


@pytest.mark.parametrize("letter", ["A", "C", "E"])
def test_welch_psd_lies_in_class_band(letter: str):
    params, left, right = _profile(letter)
    gd_mean = ISO8608_CLASSES[letter]
    edges = np.geomspace(0.02, 2.0, 9)
    for track in (left, right):
        n, gd = profile_psd(track, params.dx_m)
        ratios = []
        for lo, hi in itertools.pairwise(edges):
            sel = (n >= lo) & (n < hi)
            assert sel.sum() >= 3
            ratio = float(np.mean(gd[sel] / iso8608_gd(n[sel], gd_mean)))
            assert 0.5 < ratio < 2.0, f"class {letter}, {lo:.3f}-{hi:.3f} cycles/m: PSD / class mean = {ratio:.2f}"
            ratios.append(ratio)
        # the synthesis reproduces the class mean, not just the class band
        assert np.mean(ratios) == pytest.approx(1.0, abs=0.15)


def test_psd_of_neighbouring_class_is_outside_band():
    params, left, _ = _profile("C")
    n, gd = profile_psd(left, params.dx_m)
    sel = (n >= 0.05) & (n <= 1.0)
    ratio_to_d = float(np.mean(gd[sel] / iso8608_gd(n[sel], ISO8608_CLASSES["D"])))
    assert ratio_to_d < 0.5


def test_left_right_coherence_high_at_long_low_at_short_wavelengths():
    params, left, right = _profile("C")
    f, coh = scipy.signal.coherence(left, right, fs=1.0 / params.dx_m, nperseg=2**14)
    long_waves = coh[(f >= 0.02) & (f <= 0.06)].mean()
    short_waves = coh[(f >= 1.5) & (f <= 2.8)].mean()
    # model: gamma^2 = exp(-2 * 0.55 * n * 1.6) -> 0.96..0.90 at 0.02-0.06, 0.07..0.01 at 1.5-2.8 cycles/m
    assert long_waves > 0.85
    assert short_waves < 0.25
    assert params.coherence(0.0) == pytest.approx(1.0)
    assert params.coherence(1.0) == pytest.approx(np.exp(-0.55 * 1.6))


def test_tracks_differ_and_height_map_interpolates_between_them():
    road = iso8608_road("C", 120.0)
    x = np.linspace(30.0, 110.0, 2001)
    z_left = road.height(x, np.full_like(x, 0.8))
    z_right = road.height(x, np.full_like(x, -0.8))
    assert np.sqrt(np.mean((z_left - z_right) ** 2)) > 1e-3
    np.testing.assert_allclose(road.height(x, np.zeros_like(x)), 0.5 * (z_left + z_right), atol=1e-12)
    np.testing.assert_allclose(road.height(x, np.full_like(x, 2.0)), z_left, atol=1e-12)
    np.testing.assert_allclose(road.height(x, np.full_like(x, -2.0)), z_right, atol=1e-12)


def test_lead_in_is_flat_and_grid_layout():
    road = iso8608_road("E", 60.0)
    assert road.name == "iso8608-E"
    assert road.lead_in_m == 15.0
    assert (road.dx_m, road.dy_m, road.y0_m, road.ny) == (0.01, 0.05, -2.0, 81)
    assert road.x_end_m == pytest.approx(60.0)
    assert np.all(road.z_m[road.x_m <= 15.0] == 0.0)
    assert np.abs(road.z_m[road.x_m > 20.0]).max() > 0.01


def test_same_seed_same_road_different_seed_different_road():
    a = iso8608_road("C", 80.0, seed=1)
    b = iso8608_road("C", 80.0, seed=1)
    c = iso8608_road("C", 80.0, seed=2)
    np.testing.assert_array_equal(a.z_m, b.z_m)
    assert np.abs(a.z_m - c.z_m).max() > 1e-3


def test_unknown_class_raises_road_error():
    with pytest.raises(RoadError, match=r"'Z'.*A, B, C, D, E, F, G, H"):
        iso8608_road("Z", 100.0)
    with pytest.raises(RoadError):
        iso8608_class_gd("")


def test_bad_parameters_raise_road_error():
    with pytest.raises(RoadError, match="Nyquist"):
        Iso8608Road(n2_cpm=60.0)
    with pytest.raises(RoadError, match="gd_n0_m3"):
        Iso8608Road(gd_n0_m3=0.0)
    with pytest.raises(RoadError, match="lead-in"):
        Iso8608Road().build(10.0)


def test_500_m_road_builds_fast():
    iso8608_road("C", 50.0)  # warm up allocation and FFT
    start = time.perf_counter()
    road = iso8608_road("C", 500.0)
    elapsed = time.perf_counter() - start
    assert road.nx == 50001
    assert elapsed < 1.0


def test_the_plain_family_takes_any_roughness_and_is_the_class_preset_at_its_mean():
    """``iso8608:gd_n0_m3=X`` (the corpus's smooth roads) is the class road when X is the class mean."""
    preset = make_road("iso8608-C:seed=5", length_m=60.0)
    plain = make_road(f"iso8608:gd_n0_m3={ISO8608_CLASSES['C']!r},seed=5", length_m=60.0)
    np.testing.assert_array_equal(plain.z_m, preset.z_m)
    smooth = make_road(f"iso8608:gd_n0_m3={ISO8608_CLASSES['C'] / 64!r},seed=5", length_m=60.0)
    np.testing.assert_allclose(smooth.z_m, preset.z_m / 8.0, rtol=1e-12, atol=1e-15)  # heights scale with sqrt(Gd)
