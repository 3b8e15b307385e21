"""ISO 2631-1 / ISO 8041 comfort metrics: weighting values, frequency-domain weighting, dose metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rig.comfort.metrics import (
    COMFORT_THRESHOLDS,
    ComfortMetrics,
    comfort_label,
    comfort_metrics,
    crest_factor,
    mtvv,
    percent_change,
    rms,
    vdv,
    wd_weighting,
    weighted_signal,
    weighting_response,
    welch_psd,
    wk_weighting,
)

FS = 100.0


def _sine(f_hz: float, amp: float = 1.0, dur_s: float = 20.0, fs: float = FS, phase: float = 0.0):
    t = np.arange(round(dur_s * fs)) / fs
    return t, amp * np.sin(2 * np.pi * f_hz * t + phase)


# ISO 2631-1 Table 3 factors at nominal third-octave frequencies (REFERENCES.md gives 1, 4, 8, 16 Hz)
@pytest.mark.parametrize("f, w", [(1.0, 0.482), (4.0, 0.967), (8.0, 1.036), (16.0, 0.769),
                                  (0.5, 0.418), (2.0, 0.531), (6.3, 1.054), (10.0, 0.988),
                                  (12.5, 0.902), (31.5, 0.405)])
def test_wk_matches_iso_table(f, w):
    assert float(wk_weighting(f)) == pytest.approx(w, rel=5e-3)


@pytest.mark.parametrize("f, w", [(0.5, 0.853), (1.0, 1.011), (2.0, 0.890)])
def test_wd_matches_iso_table(f, w):
    assert float(wd_weighting(f)) == pytest.approx(w, rel=5e-3)


def test_wd_shape_flat_then_one_over_f():
    f = np.array([0.8, 1.0, 1.25, 1.6])
    assert np.all(np.abs(wd_weighting(f) - 1.0) < 0.04)
    hi = wd_weighting(np.array([8.0, 16.0]))
    assert hi[0] / hi[1] == pytest.approx(2.0, rel=0.03)  # 1/f: velocity-proportional region
    assert float(wd_weighting(0.0)) == 0.0 and float(wk_weighting(0.0)) == 0.0


def test_weighting_response_is_complex_and_vectorised():
    h = weighting_response(np.array([1.0, 4.0, 40.0]), "wk")
    assert h.dtype == complex and h.shape == (3,)
    assert np.allclose(np.abs(h), wk_weighting(np.array([1.0, 4.0, 40.0])))


def test_rms_of_sine_whole_periods():
    _, x = _sine(2.0, amp=3.0, dur_s=5.0)
    assert rms(x) == pytest.approx(3.0 / math.sqrt(2.0), rel=1e-12)


def test_vdv_of_constant():
    c, t_s = 0.7, 8.0
    x = np.full(round(t_s * FS), c)
    assert vdv(x, FS) == pytest.approx(c * t_s**0.25, rel=1e-12)


def test_mtvv_and_crest_factor_of_sine():
    _, x = _sine(5.0, amp=2.0, dur_s=10.0)
    assert mtvv(x, FS) == pytest.approx(rms(x), rel=1e-9)
    assert crest_factor(x) == pytest.approx(math.sqrt(2.0), rel=1e-9)
    assert mtvv(x[:50], FS) == pytest.approx(rms(x[:50]))  # shorter than the window


def test_mtvv_catches_a_transient():
    x = np.zeros(1000)
    x[500:600] = 1.0  # one 1 s burst in 10 s
    assert mtvv(x, FS) == pytest.approx(1.0)
    assert rms(x) == pytest.approx(math.sqrt(0.1))


@pytest.mark.parametrize("f_hz", [1.0, 4.0])
def test_weighted_sine_scaled_by_wk(f_hz):
    _, x = _sine(f_hz, amp=1.5)
    assert rms(weighted_signal(x, FS)) / rms(x) == pytest.approx(float(wk_weighting(f_hz)), rel=5e-3)


def test_weighting_near_nyquist_and_phase():
    # 40 Hz at 100 Hz sampling: a bilinear IIR would warp this; the spectral product is exact,
    # in amplitude and in phase
    t, x = _sine(40.0, amp=1.0, dur_s=10.0)
    h = complex(weighting_response(40.0, "wk"))
    expected = abs(h) * np.sin(2 * np.pi * 40.0 * t + np.angle(h))
    y = weighted_signal(x, FS)
    assert rms(y) / rms(x) == pytest.approx(abs(h), rel=5e-3)
    assert np.max(np.abs(y - expected)) < 1e-9


def test_weighting_removes_dc_and_keeps_length():
    _, x = _sine(4.0, dur_s=7.01)
    y = weighted_signal(x + 9.81, FS, "wd")
    assert y.shape == x.shape
    assert abs(np.mean(y)) < 1e-3


def test_comfort_metrics_of_known_signal():
    _, x = _sine(5.0, amp=1.0, dur_s=20.0)  # 20 samples a period: the peaks are sampled
    az = x + 0.1
    m = comfort_metrics(az, FS)
    assert isinstance(m, ComfortMetrics)
    w5 = float(wk_weighting(5.0))
    a_w = w5 / math.sqrt(2.0)  # 0.735 m/s^2
    assert m.duration_s == pytest.approx(20.0)
    assert m.az_min == pytest.approx(-0.9, abs=1e-9) and m.az_max == pytest.approx(1.1, abs=1e-9)
    assert m.az_rms == pytest.approx(math.sqrt(0.5 + 0.01), rel=1e-9)
    assert m.a_w == pytest.approx(a_w, rel=1e-6)
    assert m.mtvv == pytest.approx(a_w, rel=1e-6)
    # Wk shifts the phase, so a_w's peaks fall up to half a sample (pi/20 rad) off the grid
    assert math.sqrt(2.0) * math.cos(math.pi / 20.0) <= m.crest_factor <= math.sqrt(2.0)
    # VDV of a sine: (3/8 A^4 T)^(1/4)
    assert m.vdv == pytest.approx((3.0 / 8.0 * w5**4 * 20.0) ** 0.25, rel=1e-6)
    assert m.comfort_label == "fairly uncomfortable"
    with pytest.raises(ValueError):
        comfort_metrics(np.array([]), FS)


def test_comfort_label_boundaries():
    assert pytest.approx((0.315, 0.5612, 0.8944, 1.4142, 2.2361), abs=1e-4) == COMFORT_THRESHOLDS
    assert comfort_label(0.0) == "not uncomfortable"
    assert comfort_label(0.3149) == "not uncomfortable"
    assert comfort_label(0.315) == "a little uncomfortable"
    assert comfort_label(0.55) == "a little uncomfortable"
    assert comfort_label(0.57) == "fairly uncomfortable"
    assert comfort_label(0.7) == "fairly uncomfortable"
    assert comfort_label(1.0) == "uncomfortable"
    assert comfort_label(1.41) == "uncomfortable"
    assert comfort_label(1.42) == "very uncomfortable"
    assert comfort_label(2.2) == "very uncomfortable"
    assert comfort_label(2.3) == "extremely uncomfortable"
    assert comfort_label(10.0) == "extremely uncomfortable"


def test_welch_psd_of_sine():
    _, x = _sine(3.0, amp=2.0, dur_s=60.0)
    f, psd = welch_psd(x, FS, seg_s=4.0)
    assert f[1] - f[0] == pytest.approx(0.25)
    assert f[np.argmax(psd)] == pytest.approx(3.0)
    df = f[1] - f[0]
    assert np.sum(psd) * df == pytest.approx(np.var(x), rel=0.05)


def test_percent_change():
    assert percent_change(0.8, 1.0) == pytest.approx(-20.0)
    assert percent_change(1.5, 1.0) == pytest.approx(50.0)
    with pytest.raises(ValueError):
        percent_change(1.0, 0.0)
