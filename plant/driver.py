"""The driver: a speed holder and a steering programme.

Speed: a PI controller on the longitudinal velocity drives the wheels with
torque (its integrator is a state of the simulation, so a run is reproducible
from its state). Steering: straight, a sine at the steering wheel (thesis
section 2.3.3 uses 15 deg at 0.5 Hz), or a given time series. The steering
programme is a pure function of time; the kernel receives it sampled at every
internal step.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from plant.errors import ScenarioError

STEERING_KINDS = ("straight", "sine", "series")


@dataclass(frozen=True)
class Steering:
    """Steering-wheel angle programme.

    Attributes:
        kind: ``straight``, ``sine`` or ``series``.
        amplitude_deg: sine amplitude at the steering wheel [deg].
        frequency_hz: sine frequency [Hz].
        start_s: time the sine starts [s] (straight before).
        series_time_s / series_angle_deg: a time series, linearly interpolated and
            held at its ends (``series`` only).
    """

    kind: str = "straight"
    amplitude_deg: float = 15.0
    frequency_hz: float = 0.5
    start_s: float = 0.0
    series_time_s: tuple[float, ...] = field(default=(), repr=False)
    series_angle_deg: tuple[float, ...] = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.kind not in STEERING_KINDS:
            raise ScenarioError(f"unknown steering '{self.kind}'; use one of {', '.join(STEERING_KINDS)}")
        if not all(math.isfinite(v) for v in (self.amplitude_deg, self.frequency_hz, self.start_s)):
            raise ScenarioError("steering amplitude, frequency and start time must be finite numbers")
        if self.kind == "sine" and self.frequency_hz <= 0:
            raise ScenarioError(f"sine steering needs a positive frequency, got {self.frequency_hz} Hz")
        if self.kind == "series":
            t = np.asarray(self.series_time_s, dtype=float)
            a = np.asarray(self.series_angle_deg, dtype=float)
            if t.size < 2 or t.shape != a.shape:
                raise ScenarioError("steering series needs at least two (time, angle) pairs of equal length")
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))) or np.any(np.diff(t) <= 0):
                raise ScenarioError("steering series times must be finite and strictly increasing, angles finite")

    def angle_and_rate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Steering-wheel angle [rad] and rate [rad/s] at the times ``t_s``."""
        t = np.asarray(t_s, dtype=np.float64)
        if self.kind == "straight":
            return np.zeros_like(t), np.zeros_like(t)
        if self.kind == "sine":
            amp = math.radians(self.amplitude_deg)
            w = 2.0 * math.pi * self.frequency_hz
            tau = np.maximum(t - self.start_s, 0.0)
            on = t >= self.start_s
            return np.where(on, amp * np.sin(w * tau), 0.0), np.where(on, amp * w * np.cos(w * tau), 0.0)
        ts = np.asarray(self.series_time_s, dtype=np.float64)
        angle = np.radians(np.asarray(self.series_angle_deg, dtype=np.float64))
        slopes = np.diff(angle) / np.diff(ts)
        seg = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 2)
        inside = (t >= ts[0]) & (t <= ts[-1])
        return np.interp(t, ts, angle), np.where(inside, slopes[seg], 0.0)


def load_steering_csv(path: str | Path) -> Steering:
    """A ``series`` steering programme from a CSV file with columns ``time_s,angle_deg``."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read steering file ({exc.strerror})") from None
    if not rows or not {"time_s", "angle_deg"} <= set(rows[0]):
        raise ScenarioError(f"{path}: steering file needs a header 'time_s,angle_deg' and at least two rows")
    try:
        t = tuple(float(r["time_s"]) for r in rows)
        a = tuple(float(r["angle_deg"]) for r in rows)
    except (TypeError, ValueError):
        raise ScenarioError(f"{path}: steering file has a value that is not a number") from None
    try:
        return Steering(kind="series", series_time_s=t, series_angle_deg=a)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class SpeedController:
    """PI speed holder: drive force = m (kp e + ki integral(e)) + rolling resistance + drag.

    The defaults give a critically damped speed loop (natural frequency 1 rad/s).
    """

    kp_per_s: float = 2.0
    ki_per_s2: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp_per_s) and math.isfinite(self.ki_per_s2)) or self.kp_per_s < 0 \
                or self.ki_per_s2 < 0:
            raise ScenarioError("speed controller gains must be finite and non-negative")
