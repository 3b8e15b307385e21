"""The driver: a speed holder and a steering programme.

Speed: a PI controller on the longitudinal velocity drives the wheels with
torque (its integrator is a state of the simulation, so a run is reproducible
from its state); its target is constant or follows a
:class:`~plant.speed_profile.SpeedProfile`. Steering, open loop (a pure function
of time, sampled by the kernel at every internal step): straight with the wheel
held at zero, a sine at the steering wheel (thesis section 2.3.3 uses 15 deg at
0.5 Hz), or a given time series. Closed loop (the
:class:`~plant.lane_keeper.LaneKeeper` steers from the vehicle state, once per
output period): straight with ``lane_keeping`` (keep y = 0), the ISO 3888-1
``lane-change`` and steady ``circle`` driving (:mod:`plant.paths`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from plant.errors import ScenarioError
from plant.lane_keeper import LaneKeeper, ReferencePath
from plant.paths import CirclePath, LaneChangePath, StraightPath
from plant.time_table import read_time_table

STEERING_KINDS = ("straight", "sine", "lane-change", "circle", "series")
PATH_KINDS = ("lane-change", "circle")
MIN_CIRCLE_RADIUS_M = 10.0
"""Tightest circle accepted: the car's lock (540 deg / 16 = 34 deg at the road wheels) turns on about 4 m."""


@dataclass(frozen=True)
class Steering:
    """Steering-wheel angle programme, open loop or by the closed-loop lane keeper.

    The library default ``Steering()`` is open-loop straight (the wheel held at zero):
    the thesis dataset and the shipped models were made with it, so it stays
    bit-identical; on rough roads the car then drifts slowly sideways (0.26 m in 30 s).
    ``Steering(kind="straight", lane_keeping=True)`` keeps the lane instead, and is
    what the command line's ``--steer straight`` means. ``lane-change`` and ``circle``
    always follow their path (closed loop); ``sine`` and ``series`` are always open loop.

    Attributes:
        kind: ``straight``, ``sine``, ``lane-change``, ``circle`` or ``series``.
        amplitude_deg: sine amplitude at the steering wheel [deg].
        frequency_hz: sine frequency [Hz].
        start_s: time the sine starts [s] (straight before).
        series_time_s / series_angle_deg: a time series, linearly interpolated and
            held at its ends (``series`` only).
        lane_keeping: ``straight`` only: follow y = 0 by closed-loop steering.
        path_start_x_m: world x where the lane change's entry lane, or the circle, begins [m]
            (default 20: after the roads' 15 m flat lead-in and a few metres to settle).
        lane_offset_m: lane change lateral offset [m], positive to the left.
        circle_radius_m: circle radius [m], positive = turning left (ISO 8855).
        lane_keeper: the closed-loop driver's gains.
    """

    kind: str = "straight"
    amplitude_deg: float = 15.0
    frequency_hz: float = 0.5
    start_s: float = 0.0
    series_time_s: tuple[float, ...] = field(default=(), repr=False)
    series_angle_deg: tuple[float, ...] = field(default=(), repr=False)
    lane_keeping: bool = False
    path_start_x_m: float = 20.0
    lane_offset_m: float = 3.5
    circle_radius_m: float = 40.0
    lane_keeper: LaneKeeper = field(default_factory=LaneKeeper, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in STEERING_KINDS:
            raise ScenarioError(f"unknown steering '{self.kind}'; use one of {', '.join(STEERING_KINDS)}")
        if not all(math.isfinite(v) for v in (self.amplitude_deg, self.frequency_hz, self.start_s)):
            raise ScenarioError("steering amplitude, frequency and start time must be finite numbers")
        if not all(math.isfinite(v) for v in (self.path_start_x_m, self.lane_offset_m, self.circle_radius_m)):
            raise ScenarioError("path start, lane offset and circle radius must be finite numbers")
        if self.lane_keeping and self.kind != "straight":
            raise ScenarioError(f"lane keeping goes with straight steering, not {self.kind} (lane-change and circle "
                                "always follow their path; sine and series are open loop)")
        if self.kind == "circle" and abs(self.circle_radius_m) < MIN_CIRCLE_RADIUS_M:
            raise ScenarioError(f"circle radius must be at least {MIN_CIRCLE_RADIUS_M:g} m (either sign), got "
                                f"{self.circle_radius_m:g} m")
        if self.kind == "sine" and self.frequency_hz <= 0:
            raise ScenarioError(f"sine steering needs a positive frequency, got {self.frequency_hz} Hz")
        if self.kind == "series":
            t = np.asarray(self.series_time_s, dtype=float)
            a = np.asarray(self.series_angle_deg, dtype=float)
            if t.size < 2 or t.shape != a.shape:
                raise ScenarioError("steering series needs at least two (time, angle) pairs of equal length")
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))) or np.any(np.diff(t) <= 0):
                raise ScenarioError("steering series times must be finite and strictly increasing, angles finite")

    @property
    def closed_loop(self) -> bool:
        """True when the lane keeper steers (from the state), not a programme of time."""
        return self.kind in PATH_KINDS or (self.kind == "straight" and self.lane_keeping)

    def path(self) -> ReferencePath:
        """A fresh reference path for one run (closed loop only)."""
        if self.kind == "lane-change":
            return LaneChangePath(self.path_start_x_m, self.lane_offset_m)
        if self.kind == "circle":
            return CirclePath(self.circle_radius_m, self.path_start_x_m)
        if self.closed_loop:
            return StraightPath()
        raise ScenarioError(f"{self.kind} steering is open loop: it has no path")

    def angle_and_rate(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Steering-wheel angle [rad] and rate [rad/s] at the times ``t_s`` (open loop only)."""
        if self.closed_loop:
            raise ScenarioError(f"{self.kind} steering is closed loop: the simulator's driver computes it from "
                                "the vehicle state")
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
    path, t, a = read_time_table(path, "angle_deg", "steering file")
    try:
        return Steering(kind="series", series_time_s=t, series_angle_deg=a)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class SpeedController:
    """PI speed holder: drive force = m (kp e + ki integral(e) + a_target) + rolling resistance + drag.

    ``a_target`` is the speed profile's slope (feed-forward; zero at constant speed).

    The defaults give a critically damped speed loop (natural frequency 1 rad/s).
    """

    kp_per_s: float = 2.0
    ki_per_s2: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp_per_s) and math.isfinite(self.ki_per_s2)) or self.kp_per_s < 0 \
                or self.ki_per_s2 < 0:
            raise ScenarioError("speed controller gains must be finite and non-negative")
