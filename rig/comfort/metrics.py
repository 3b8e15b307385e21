"""Ride-comfort metrics after ISO 2631-1, with the weighting filters as ISO 8041 defines them.

The weightings Wk (vertical) and Wd (horizontal) are the products of a band limit (high-pass Hh,
low-pass Hl), an acceleration-velocity transition Ht and an upward step Hs (Wk only); see
``/work/shared/REFERENCES.md``. Weighting is done in the frequency domain: a bilinear/time-domain
filter at the rig's 100 Hz sampling distorts the response near Nyquist, while multiplying the
spectrum by the exact complex response does not. Accelerations are in m/s^2 throughout.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import signal

from common.stats import rms

Weighting = Literal["wk", "wd"]
_Q_BAND = 1.0 / math.sqrt(2.0)  # Q1 = Q2: Butterworth band limits (the table's 0.71 is rounded)


@dataclass(frozen=True)
class WeightingParams:
    """Corner frequencies (Hz) and quality factors of one ISO 8041 weighting; f5 = None: no step."""

    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None
    q1: float = _Q_BAND
    q2: float = _Q_BAND


WK = WeightingParams(f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)
WD = WeightingParams(f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63)
WEIGHTINGS: dict[str, WeightingParams] = {"wk": WK, "wd": WD}


def weighting_stages(kind: Weighting = "wk", omega=lambda f_hz: 2.0 * math.pi * f_hz,
                     band_limit: bool = True) -> list[tuple[list[float], list[float]]]:
    """The ISO 8041 stages as analog (numerator, denominator) polynomials in s, highest power first.

    Hh, Hl (only with ``band_limit``), Ht and, for Wk, Hs. ``omega(f)`` maps each corner frequency [Hz]
    to its angular frequency: 2 pi f for the exact response, a prewarped one for a digital filter
    (:mod:`rig.comfort.causal_weighting`), so both use the same stages.
    """
    p = WEIGHTINGS[kind]
    w1, w2, w3, w4 = (omega(f) for f in (p.f1, p.f2, p.f3, p.f4))
    stages = [([1.0, 0.0, 0.0], [1.0, w1 / p.q1, w1**2])]  # Hh: s^2 / (s^2 + w1 s / Q1 + w1^2)
    if band_limit:
        stages.append(([0.0, 0.0, w2**2], [1.0, w2 / p.q2, w2**2]))  # Hl
    stages.append(([0.0, w4**2 / w3, w4**2], [1.0, w4 / p.q4, w4**2]))  # Ht: (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)
    if p.f5 is not None and p.f6 is not None and p.q5 is not None and p.q6 is not None:
        w5, w6 = omega(p.f5), omega(p.f6)
        stages.append(([1.0, w5 / p.q5, w5**2], [1.0, w6 / p.q6, w6**2]))  # Hs, the upward step
    return stages


def weighting_response(freq_hz: np.ndarray | float, kind: Weighting = "wk") -> np.ndarray:
    """Complex response Hh Hl Ht Hs at s = j 2 pi f (dimensionless); phase matters for VDV and MTVV."""
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    h = np.ones_like(s)
    for b, a in weighting_stages(kind):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


def wk_weighting(freq_hz: np.ndarray | float) -> np.ndarray:
    """|Wk(f)|, the ISO 2631-1 vertical (z-axis, seated) weighting factor."""
    return np.abs(weighting_response(freq_hz, "wk"))


def wd_weighting(freq_hz: np.ndarray | float) -> np.ndarray:
    """|Wd(f)|, the ISO 2631-1 horizontal (x/y-axis) weighting factor."""
    return np.abs(weighting_response(freq_hz, "wd"))


def weighted_signal(a: np.ndarray, fs_hz: float, weighting: Weighting = "wk") -> np.ndarray:
    """Frequency-weighted acceleration a_w(t) in m/s^2, same length as ``a``.

    rfft -> multiply by the complex response -> irfft. The mean is not removed: Hh(0) = 0 removes DC.
    The weighting is circular (the record is treated as periodic), which is exact for whole periods
    and for long records spreads the start/end transient of the 0.4 Hz high-pass over the ends.
    """
    a = np.asarray(a, dtype=float)
    n = a.size
    if n == 0:
        return a.copy()
    spec = np.fft.rfft(a)
    h = weighting_response(np.fft.rfftfreq(n, d=1.0 / fs_hz), weighting)
    return np.fft.irfft(spec * h, n=n)


def vdv(a_w: np.ndarray, fs_hz: float) -> float:
    """Vibration dose value (integral a_w^4 dt)^(1/4), m/s^1.75; the fourth power stresses shocks."""
    a_w = np.asarray(a_w, dtype=float)
    return float((np.sum(a_w**4) / fs_hz) ** 0.25)


def mtvv(a_w: np.ndarray, fs_hz: float, window_s: float = 1.0) -> float:
    """Maximum transient vibration value, m/s^2: max running RMS over a rectangular ``window_s`` window.

    A record shorter than the window gives the RMS of the whole record.
    """
    a_w = np.asarray(a_w, dtype=float)
    n = max(1, round(window_s * fs_hz))
    if a_w.size <= n:
        return rms(a_w)
    c = np.concatenate(([0.0], np.cumsum(a_w**2)))
    mean_sq = (c[n:] - c[:-n]) / n
    return float(np.sqrt(max(float(np.max(mean_sq)), 0.0)))


def crest_factor(a_w: np.ndarray) -> float:
    """Peak |a_w| / RMS (dimensionless); the basic RMS method is valid up to 9. NaN for a zero signal."""
    r = rms(a_w)
    return float(np.max(np.abs(a_w)) / r) if r > 0.0 else math.nan


# ISO 2631-1 comfort reactions (m/s^2). The bands overlap; the open-ended bands are closed by one
# octave (factor 2, the width of each inner band) so that every band has a geometric centre.
COMFORT_BANDS: tuple[tuple[str, float, float], ...] = (
    ("not uncomfortable", 0.315 / 2.0, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, 4.0),
)
_CENTRES = [math.sqrt(lo * hi) for _, lo, hi in COMFORT_BANDS]
# Nearest centre in log scale <=> below the geometric midpoint of adjacent centres. The thresholds
# are 0.315, 0.561, 0.894, 1.414, 2.236 m/s^2: each lies inside the overlap of its two bands.
COMFORT_THRESHOLDS: tuple[float, ...] = tuple(math.sqrt(a * b) for a, b in itertools.pairwise(_CENTRES))


def comfort_label(a_w: float) -> str:
    """ISO 2631-1 comfort reaction for a weighted RMS ``a_w`` (m/s^2).

    Picks the band whose centre (geometric mean of its bounds) is nearest in log scale; a tie goes
    to the harsher label, so exactly 0.315 m/s^2 is "a little uncomfortable", as ISO's "< 0.315" implies.
    """
    for (label, _, _), threshold in zip(COMFORT_BANDS, COMFORT_THRESHOLDS, strict=False):
        if a_w < threshold and not math.isclose(a_w, threshold, rel_tol=1e-12):
            return label
    return COMFORT_BANDS[-1][0]


@dataclass(frozen=True)
class ComfortMetrics:
    """Comfort summary of one vertical acceleration record (m/s^2, VDV in m/s^1.75, duration in s)."""

    duration_s: float
    az_min: float
    az_max: float
    az_rms: float
    a_w: float
    vdv: float
    mtvv: float
    crest_factor: float
    comfort_label: str


def comfort_metrics(az: np.ndarray, fs_hz: float) -> ComfortMetrics:
    """Raw statistics of ``az`` and its Wk-weighted a_w, VDV, MTVV, crest factor and comfort label."""
    az = np.asarray(az, dtype=float)
    if az.size == 0:
        raise ValueError("empty acceleration record")
    aw_t = weighted_signal(az, fs_hz, "wk")
    a_w = rms(aw_t)
    return ComfortMetrics(
        duration_s=az.size / fs_hz, az_min=float(az.min()), az_max=float(az.max()), az_rms=rms(az),
        a_w=a_w, vdv=vdv(aw_t, fs_hz), mtvv=mtvv(aw_t, fs_hz), crest_factor=crest_factor(aw_t),
        comfort_label=comfort_label(a_w),
    )


def welch_psd(a: np.ndarray, fs_hz: float, seg_s: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """One-sided PSD by Welch's method (Hann, 50 % overlap): f in Hz, psd in (m/s^2)^2/Hz.

    Segments of ``seg_s`` seconds (resolution 1/seg_s Hz), shortened to the record if needed; the
    PSD integrates to the variance of ``a`` (each segment's mean is removed).
    """
    a = np.asarray(a, dtype=float)
    nperseg = max(1, min(a.size, round(seg_s * fs_hz)))
    f, psd = signal.welch(a, fs=fs_hz, window="hann", nperseg=nperseg, noverlap=nperseg // 2,
                          scaling="density")
    return f, psd


def percent_change(new: float, reference: float) -> float:
    """100 (new - reference) / reference, in %; negative means ``new`` is lower (e.g. better comfort)."""
    if reference == 0:
        raise ValueError("percent change relative to zero")
    return 100.0 * (new - reference) / reference
