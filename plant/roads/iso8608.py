"""ISO 8608 random roads (classes A..H) and the grid layout every generated road shares.

ISO 8608 describes road roughness by the one-sided displacement PSD of a wheel
track, ``Gd(n) = Gd(n0) (n / n0)^-2`` with spatial frequency ``n`` in cycles/m
and ``n0 = 0.1`` cycles/m. The classes are a factor 4 apart in ``Gd(n0)``; each
spans x0.5..x2 of its geometric mean. Only the spatial-frequency form is used
here (the angular form, ``Omega0 = 1 rad/m``, has different numbers and is a
common source of factor-(2 pi) errors).

Synthesis is harmonic superposition on the frequency grid ``n_k = k / L`` of the
profile length ``L``::

    z(x) = sum_k a_k cos(2 pi n_k x + phi_k),   a_k = sqrt(2 Gd(n_k) dn),  dn = 1 / L

evaluated with one inverse real FFT. Because the harmonics are orthogonal over
``L``, the sample variance over the profile equals ``sum a_k^2 / 2``; ``Gd dn``
is taken as the exact integral of ``Gd`` over each harmonic's frequency bin
(clipped to the band), so the sample RMS equals the band RMS
``sigma^2 = Gd(n0) n0^2 (1/n1 - 1/n2)`` exactly for profiles longer than
``1 / (2 n1)`` (about 45 m). Shorter profiles cannot hold the longest
wavelengths and are correspondingly smoother.

Left and right wheel tracks are partially coherent (modelling assumption, not
part of ISO 8608): the right-track harmonic is
``gamma(n) * common + sqrt(1 - gamma(n)^2) * independent`` with coherence
``gamma(n) = exp(-0.55 n track)``. The independent part is the common harmonic
shifted by +90 or -90 degrees with a random sign (so it is uncorrelated with the
common part), which keeps each track's amplitude spectrum exactly ISO; the net
effect is a random phase lag of +-acos(gamma) per harmonic. Long waves are
therefore felt by both wheels alike (heave, pitch) and short ones differ
(roll). Between the tracks the height map interpolates linearly in y; outside
them it holds the track value.

:class:`GridLayout` lives here, not with the synthetic roads, because the
synthetic fatigue road is built on top of this module.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from plant.errors import RoadError
from plant.roads.family import Family, register
from plant.roads.grid import RoadGrid
from plant.roads.grid_layout import GridLayout
from plant.roads.lazy import LazyRoad

#: ISO 8608 reference spatial frequency [cycles/m].
N0_CPM = 0.1
#: Default seed of every random road.
DEFAULT_SEED = 8608

#: Geometric mean of Gd(n0) per ISO 8608 class [m^3]; each class spans x0.5..x2 of it.
ISO8608_CLASSES: Mapping[str, float] = MappingProxyType({letter: 16e-6 * 4.0**i for i, letter in enumerate("ABCDEFGH")})


def iso8608_class_gd(letter: str) -> float:
    """Geometric-mean ``Gd(n0)`` [m^3] of ISO 8608 class ``letter`` (A..H, case-insensitive)."""
    key = str(letter).strip().upper()
    if key not in ISO8608_CLASSES:
        raise RoadError(f"unknown ISO 8608 road class '{letter}': use one of {', '.join(ISO8608_CLASSES)}")
    return ISO8608_CLASSES[key]


def iso8608_gd(n_cpm: np.ndarray | float, gd_n0_m3: float) -> np.ndarray:
    """ISO 8608 displacement PSD ``Gd(n) = Gd(n0) (n / n0)^-2`` [m^3] at ``n`` [cycles/m]."""
    n = np.asarray(n_cpm, dtype=np.float64)
    return gd_n0_m3 * (n / N0_CPM) ** -2


def iso8608_sigma_m(gd_n0_m3: float, n1_cpm: float = 0.011, n2_cpm: float = 2.83) -> float:
    """RMS elevation [m] of the ISO 8608 PSD over the band n1..n2 [cycles/m]."""
    return math.sqrt(gd_n0_m3 * N0_CPM**2 * (1.0 / n1_cpm - 1.0 / n2_cpm))


@dataclass(frozen=True, kw_only=True)
class Iso8608Road(GridLayout):
    """Parameters of an ISO 8608 random road.

    Attributes:
        name: road name for the :class:`RoadGrid`.
        gd_n0_m3: ``Gd(n0)`` [m^3]; the default is the class C mean.
        n1_cpm, n2_cpm: synthesised band [cycles/m] (wavelengths 91 m .. 0.35 m).
        track_m: lateral distance of the left and right wheel tracks [m].
        coherence_decay: ``a`` in ``gamma(n) = exp(-a n track)`` [-].
        seed: seed of the numpy random generator (phases).
    """

    name: str = "iso8608"
    gd_n0_m3: float = ISO8608_CLASSES["C"]
    n1_cpm: float = 0.011
    n2_cpm: float = 2.83
    track_m: float = 1.6
    coherence_decay: float = 0.55
    seed: int = DEFAULT_SEED

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.gd_n0_m3 > 0:
            raise RoadError(f"road '{self.name}': gd_n0_m3={self.gd_n0_m3} must be > 0")
        if not 0 < self.n1_cpm < self.n2_cpm < 0.5 / self.dx_m:
            raise RoadError(
                f"road '{self.name}': need 0 < n1 ({self.n1_cpm}) < n2 ({self.n2_cpm}) < "
                f"Nyquist 1/(2 dx) ({0.5 / self.dx_m:g} cycles/m)"
            )
        if not 0 < self.track_m <= 2.0 * self.half_width_m:
            raise RoadError(
                f"road '{self.name}': track_m={self.track_m} must be > 0 and fit the road width "
                f"({2.0 * self.half_width_m:g} m)"
            )
        if not self.coherence_decay >= 0:
            raise RoadError(f"road '{self.name}': coherence_decay={self.coherence_decay} must be >= 0")

    @property
    def sigma_m(self) -> float:
        """Band RMS elevation of one track [m]."""
        return iso8608_sigma_m(self.gd_n0_m3, self.n1_cpm, self.n2_cpm)

    def coherence(self, n_cpm: np.ndarray | float) -> np.ndarray:
        """Left/right coherence ``gamma(n)`` [-] at spatial frequency ``n`` [cycles/m]."""
        return np.exp(-self.coherence_decay * np.asarray(n_cpm, dtype=np.float64) * self.track_m)

    def _profiles(self, n_samples: int) -> tuple[np.ndarray, np.ndarray]:
        """Periodic left/right profiles [m] of ``n_samples`` points (period ``n_samples * dx``)."""
        length = n_samples * self.dx_m
        k = np.arange(max(1, math.ceil(self.n1_cpm * length - 0.5)), math.floor(self.n2_cpm * length + 0.5) + 1)
        k = k[k < n_samples / 2]
        lo = np.maximum(self.n1_cpm, (k - 0.5) / length)
        hi = np.minimum(self.n2_cpm, (k + 0.5) / length)
        keep = hi > lo
        k, lo, hi = k[keep], lo[keep], hi[keep]
        # exact integral of Gd over each harmonic's bin: Gd(n0) n0^2 (1/lo - 1/hi)
        amplitude = np.sqrt(2.0 * self.gd_n0_m3 * N0_CPM**2 * (1.0 / lo - 1.0 / hi))
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, 2.0 * np.pi, size=k.size)
        lag = np.where(rng.random(k.size) < 0.5, -1.0, 1.0) * np.arccos(self.coherence(k / length))
        spectrum = np.zeros((2, n_samples // 2 + 1), dtype=np.complex128)
        scale = 0.5 * n_samples * amplitude
        spectrum[0, k] = scale * np.exp(1j * phase)
        spectrum[1, k] = scale * np.exp(1j * (phase + lag))
        left, right = np.fft.irfft(spectrum, n=n_samples, axis=-1)
        return left, right

    def tracks(self, length_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grid x [m] and the left / right track elevations [m] (lead-in and taper applied).

        Cheaper than :meth:`build` when only the wheel tracks are needed (PSD checks).
        """
        x = self.x_axis(self.name, length_m)
        start = round(self.lead_in_m / self.dx_m)
        period = x.size - 1 - start
        left = np.zeros_like(x)
        right = np.zeros_like(x)
        if period >= 2:
            p_left, p_right = self._profiles(period)
            # the profile is periodic over its length, so its last sample repeats the first
            left[start:] = np.append(p_left, p_left[0])
            right[start:] = np.append(p_right, p_right[0])
        w = self.window(x)
        return x, w * left, w * right

    def _blend(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Elevations [m] across the road from the two tracks' (linear between them, held outside)."""
        weight_left = np.clip((self.y_axis() + 0.5 * self.track_m) / self.track_m, 0.0, 1.0)
        return right[:, None] + (left - right)[:, None] * weight_left[None, :]

    def build(self, length_m: float) -> RoadGrid:
        """The height map [m] over ``0 .. length_m`` [m]."""
        _, left, right = self.tracks(length_m)
        return self.grid(self.name, self._blend(left, right), self.describe())

    def lazy(self, length_m: float) -> LazyRoad:
        """As :meth:`build`, rows when asked: the two tracks are whole (1-D, small), the blend per block."""
        _, left, right = self.tracks(length_m)
        return self.lazy_grid(left.size, self.y_axis().size, lambda i0, i1: self._blend(left[i0:i1], right[i0:i1]),
                              self.describe())

    def describe(self) -> str:
        return (
            f"ISO 8608 random road, Gd(n0)={self.gd_n0_m3 * 1e6:g}e-6 m^3, band {self.n1_cpm:g}-{self.n2_cpm:g} "
            f"cycles/m, RMS {self.sigma_m * 1e3:.1f} mm, tracks +-{0.5 * self.track_m:g} m "
            f"coherence exp(-{self.coherence_decay:g} n track), seed {self.seed}, {self.lead_in_m:g} m flat lead-in"
        )


def iso8608_road(road_class: str, length_m: float, seed: int = DEFAULT_SEED) -> RoadGrid:
    """A class-mean ISO 8608 road of ``length_m`` [m], named ``iso8608-<class>``."""
    gd = iso8608_class_gd(road_class)
    letter = road_class.strip().upper()
    return Iso8608Road(name=f"iso8608-{letter}", gd_n0_m3=gd, seed=seed).build(length_m)


def profile_psd(z_m: np.ndarray, dx_m: float, nperseg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of a profile: (n [cycles/m], Gd [m^3]), zero frequency dropped.

    ``nperseg`` defaults to 2^15 samples (327 m at dx = 0.01 m, resolving
    0.003 cycles/m) or the profile length if shorter; Hann window, 50 % overlap.
    """
    z = np.asarray(z_m, dtype=np.float64)
    if z.ndim != 1 or z.size < 16:
        raise RoadError(f"profile_psd: need a 1-D profile of at least 16 samples, got shape {z.shape}")
    segment = min(z.size, 2**15) if nperseg is None else min(z.size, int(nperseg))
    import scipy.signal  # here: scipy.signal is 88 MB of a plant process that never estimates a PSD

    n, gd = scipy.signal.welch(z, fs=1.0 / dx_m, window="hann", nperseg=segment, detrend="constant")
    return n[1:], gd[1:]


for _letter in ISO8608_CLASSES:
    register(Family(f"iso8608-{_letter}", Iso8608Road,
                    f"ISO 8608 random road, class {_letter} mean roughness, partially coherent tracks",
                    preset={"gd_n0_m3": ISO8608_CLASSES[_letter]}))
register(Family("iso8608", Iso8608Road, "ISO 8608 random road of any roughness (gd_n0_m3), partially coherent tracks"))
