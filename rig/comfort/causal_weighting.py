"""A causal (running) ISO 2631 weighting for live displays: Wk or Wd as a digital IIR filter.

The evaluation weights whole records in the frequency domain (:func:`rig.comfort.metrics.weighted_signal`),
which is exact but needs the whole record. A live dashboard sees one sample at a time, so it filters
with the same ISO 8041 transfer function (high-pass Hh, transition Ht, step Hs) mapped to the
sampling rate by the bilinear transform with each stage's corner frequency prewarped. The 100 Hz band
limit Hl is left out: above the Nyquist frequency of a 100-500 Hz bus it cannot be represented and
below it its gain is within 2 % of 1 up to 20 Hz. At 100 Hz sampling what remains agrees with the exact
response within 1 % up to 12.5 Hz and is 8 % low at 20 Hz (at 500 Hz: within 0.5 % up to 25 Hz; tested).
A car body's acceleration lies mostly below 12.5 Hz, so the running a_w is close to the evaluation's
(tested on a plant record), but it is a live display figure, not a substitute for the evaluation's.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from rig.comfort.metrics import Weighting, weighting_stages


def _prewarped(f_hz: float, fs_hz: float) -> float:
    """The analog angular frequency that the bilinear transform maps onto ``f_hz`` exactly."""
    return 2.0 * fs_hz * math.tan(math.pi * min(f_hz, 0.45 * fs_hz) / fs_hz)


def weighting_sos(fs_hz: float, kind: Weighting = "wk") -> np.ndarray:
    """Second-order sections of the causal weighting at ``fs_hz`` (Hh Ht [Hs], no Hl)."""
    sos = []
    for b, a in weighting_stages(kind, omega=lambda f: _prewarped(f, fs_hz), band_limit=False):
        bz, az = signal.bilinear(b, a, fs=fs_hz)
        sos.append(np.concatenate([np.pad(bz, (3 - len(bz), 0)), np.pad(az, (3 - len(az), 0))]) / az[0])
    return np.array(sos)


class RunningWeightedRms:
    """RMS of a signal and of its causal weighting, updated sample by sample (m/s^2 in, m/s^2 out).

    Samples wait in a short list and are filtered in batches (scipy's sosfilt costs about the same
    for 1 sample as for 64), when :attr:`rms` or :attr:`a_w` is read or 64 have gathered.
    """

    BATCH = 64

    def __init__(self, fs_hz: float, kind: Weighting = "wk") -> None:
        self.fs_hz = fs_hz
        self._sos = weighting_sos(fs_hz, kind)
        self._zi = np.zeros((self._sos.shape[0], 2))
        self._pending: list[float] = []
        self._n = 0
        self._sq = 0.0
        self._sq_w = 0.0

    def add(self, samples: np.ndarray | list[float]) -> None:
        """Take the next samples in order."""
        self._pending.extend(float(v) for v in np.ravel(samples))
        if len(self._pending) >= self.BATCH:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        x = np.asarray(self._pending, dtype=float)
        self._pending.clear()
        y, self._zi = signal.sosfilt(self._sos, x, zi=self._zi)
        self._n += x.size
        self._sq += float(np.dot(x, x))
        self._sq_w += float(np.dot(y, y))

    @property
    def n(self) -> int:
        """Samples taken so far."""
        return self._n + len(self._pending)

    @property
    def rms(self) -> float:
        self._flush()
        return math.sqrt(self._sq / self._n) if self._n else float("nan")

    @property
    def a_w(self) -> float:
        """The running weighted RMS, m/s^2."""
        self._flush()
        return math.sqrt(self._sq_w / self._n) if self._n else float("nan")
