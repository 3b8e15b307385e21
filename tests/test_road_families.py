"""Road families: the spec syntax, and each family's shape or spectrum against its formula."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.errors import RoadError
from plant.roads import family as families
from plant.roads.obstacles import watts_profile
from plant.roads.registry import ROAD_NAMES, make_road
from plant.roads.spec import parse_road_spec

LENGTH_M = 200.0


def _track(road, y_m: float) -> np.ndarray:
    return road.z_m[:, int(np.argmin(np.abs(road.y_m - y_m)))]


def _after(road, start_m: float) -> tuple[np.ndarray, np.ndarray]:
    """s (distance after the lead-in and taper) and the row indices of the profile proper."""
    x = road.x_m
    keep = x >= road.lead_in_m + start_m
    return x[keep] - road.lead_in_m, keep


def test_spec_parsing_types_and_errors():
    s = parse_road_spec("waves:wavelength_m=12,amplitude_m=0.02")
    assert s.family.name == "waves" and s.values == {"wavelength_m": 12.0, "amplitude_m": 0.02}
    assert parse_road_spec("ISO8608-c:seed=0x10").values == {"seed": 16}
    assert parse_road_spec("fatigue:stagger=no").values == {"stagger": False}
    assert parse_road_spec("pothole:side=both").values == {"side": "both"}
    cases = {
        "cleets": ["unknown road 'cleets'", "did you mean cleats"],
        "waves:wavelenght_m=3": ["waves has no parameter 'wavelenght_m'", "did you mean wavelength_m", "amplitude_m"],
        "waves:amplitude_m=big": ["amplitude_m=big is not a number"],
        "iso8608-C:seed=1.5": ["seed=1.5 is not a whole number"],
        "iso8608-C:gd_n0_m3=1": ["fixed by the name iso8608-C"],
        "waves:12": ["'12' is not KEY=VALUE"],
        "bump:height_m=3": ["height_m < length_m / 2"],
        "mixed:families=waves+mixed": ["'mixed' in families= is not a family it can mix"],
    }
    for spec, words in cases.items():
        with pytest.raises(RoadError) as info:
            make_road(spec, length_m=LENGTH_M)
        assert "\n" not in str(info.value)
        assert all(w in str(info.value) for w in words), str(info.value)


def test_every_family_builds_and_is_listed():
    assert set(ROAD_NAMES) == set(families.names())
    for name in ROAD_NAMES:
        if name in ("iso8608-G", "iso8608-H"):
            continue  # built, but rough beyond what the car can drive (see plant/drivable.py)
        road = make_road(name, length_m=LENGTH_M)
        assert road.name == name and road.x_end_m == pytest.approx(LENGTH_M)
        assert np.all(road.z_m[: round(road.lead_in_m / road.dx_m)] == 0.0)  # flat lead-in


def test_seed_flag_applies_unless_the_spec_sets_one():
    a = make_road("iso8608-C", length_m=LENGTH_M, seed=3)
    b = make_road("iso8608-C:seed=3", length_m=LENGTH_M, seed=99)
    assert np.array_equal(a.z_m, b.z_m)
    assert not np.array_equal(a.z_m, make_road("iso8608-C", length_m=LENGTH_M).z_m)


def test_waves_are_a_sine_of_their_wavelength_amplitude_and_phase():
    road = make_road("waves:wavelength_m=8,amplitude_m=0.015,phase_lr_deg=90", length_m=LENGTH_M)
    s, keep = _after(road, 2.0)
    right, left = _track(road, -0.8)[keep], _track(road, 0.8)[keep]
    np.testing.assert_allclose(right, 0.015 * np.sin(2 * np.pi * s / 8), atol=1e-12)
    np.testing.assert_allclose(left, 0.015 * np.sin(2 * np.pi * s / 8 + math.pi / 2), atol=1e-12)
    spectrum = np.abs(np.fft.rfft(right[: 8 * 2000]))  # 20 whole wavelengths at 1 cm
    freq = np.fft.rfftfreq(8 * 2000, d=road.dx_m)
    assert freq[np.argmax(spectrum)] == pytest.approx(1 / 8)


def test_speed_bump_is_the_watts_circular_arc():
    road = make_road("bump:height_m=0.08,length_m=3.7,first_m=10,spacing_m=0", length_m=LENGTH_M)
    s, keep = _after(road, 0.0)
    z = road.z_m[keep, 0]
    bump = (s >= 10) & (s <= 13.7)
    assert z.max() == pytest.approx(0.08, abs=1e-6) and np.all(z[~bump] == 0.0)
    radius = (3.7**2 / 4 + 0.08**2) / (2 * 0.08)
    xi = 3.7 / 4
    expected = math.sqrt(radius**2 - (xi - 3.7 / 2) ** 2) - (radius - 0.08)
    assert watts_profile(np.array([xi]), 3.7, 0.08)[0] == pytest.approx(expected)
    assert np.ptp(road.z_m[keep][bump], axis=1).max() == 0.0  # full width
    assert np.sum(z > 0) == pytest.approx(370, abs=2)  # one hump, 3.7 m at 1 cm


def test_potholes_have_their_depth_length_and_side():
    road = make_road("pothole:depth_m=0.05,length_m=0.6,side=left,first_m=5,spacing_m=20", length_m=LENGTH_M)
    s, keep = _after(road, 0.0)
    left, right = _track(road, 0.8)[keep], _track(road, -0.8)[keep]
    assert left.min() == pytest.approx(-0.05, abs=1e-4) and np.all(right == 0.0)
    holes = s[left < -1e-9]
    assert holes.min() == pytest.approx(5.0, abs=0.02)
    first = holes[holes < 6.0]
    assert first.max() - first.min() == pytest.approx(0.6, abs=0.03)
    assert np.sum(np.diff((left < -1e-9).astype(int)) == 1) == len(np.arange(5.0, s.max() - 0.6, 20.0))


def test_corrugations_at_an_angle_shift_across_the_road():
    road = make_road("corrugations:height_m=0.02,spacing_m=1.5,angle_deg=30", length_m=LENGTH_M)
    _, keep = _after(road, 2.0)
    centre, left = _track(road, 0.0)[keep], _track(road, 1.0)[keep]
    spectrum = np.abs(np.fft.rfft(centre - centre.mean()))
    assert np.fft.rfftfreq(centre.size, d=road.dx_m)[np.argmax(spectrum)] == pytest.approx(1 / 1.5, rel=0.01)
    lag = np.argmax(np.correlate(left[:3000], centre[:3000], "full")) - 2999
    assert lag * road.dx_m % 1.5 == pytest.approx(math.tan(math.radians(30)) * 1.0 % 1.5, abs=0.02)
    assert centre.max() == pytest.approx(0.02, abs=1e-6)


def test_mixed_is_its_segments_and_deterministic():
    spec = "mixed:seed=4,segment_m=30,blend_m=2,families=waves+bump"
    road = make_road(spec, length_m=LENGTH_M)
    assert np.array_equal(road.z_m, make_road(spec, length_m=LENGTH_M).z_m)
    assert not np.array_equal(road.z_m, make_road(spec.replace("seed=4", "seed=5"), length_m=LENGTH_M).z_m)
    params = families.get("mixed").make({"seed": 4, "segment_m": 30.0, "blend_m": 2.0, "families": "waves+bump"})
    drawn = params.draw(6)
    assert {f.name for f, _ in drawn} <= {"waves", "bump"}
    assert road.description.count("waves") + road.description.count("bump") >= 6
    start = round(road.lead_in_m / road.dx_m)
    seg = round(30.0 / road.dx_m)
    for k in (1, 2):  # the interior of a segment (past its cross-fade) is that family's road
        fam, seed = drawn[k]
        part = params.segment(fam, seed, 32.0)
        i0 = start + k * seg
        np.testing.assert_array_equal(road.z_m[i0 + 300:i0 + seg], part[300:seg])
