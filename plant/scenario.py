"""What to simulate: the manoeuvre, the damper mode, the rates, the four-post rig input.

Also the thesis's scenario matrix: four roads x three speeds with the data
collection times of Table 2.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dbc.contract import default_contract
from plant.driver import SpeedController, Steering
from plant.errors import ScenarioError
from plant.speed_profile import SpeedProfile

DAMPER_MODES = ("passive", "semi-active")

# Table 2.2: data collection time [s] per road and speed [km/h].
THESIS_DURATIONS_S: dict[str, dict[float, float]] = {
    "parallel": {10.0: 30.0, 20.0: 24.48, 25.0: 24.2},
    "angled": {10.0: 30.0, 20.0: 30.0, 25.0: 24.42},
    "cleats": {10.0: 30.0, 20.0: 30.0, 25.0: 29.62},
    "fatigue": {10.0: 30.0, 20.0: 21.15, 25.0: 17.53},
}
THESIS_ROADS = tuple(THESIS_DURATIONS_S)
THESIS_SPEEDS_KMH = (10.0, 20.0, 25.0)


@dataclass(frozen=True)
class Scenario:
    """One run: target speed, duration, steering, damper mode.

    Attributes:
        speed_kmh: speed the driver holds (also the initial speed) [km/h]; 0 = standstill.
            With a speed profile: the initial speed, which must be the profile's speed at t = 0.
        duration_s: simulated time [s].
        steering: steering-wheel programme.
        damper_mode: ``passive`` (Table 2.1 linear damping, the reference) or
            ``semi-active`` (the current-controlled map; currents come from step()).
        initial_current_a: valve current before the first command (semi-active) [A];
            None = the damper's fail-safe (passive-equivalent) current.
        start_x_m: x of the rear axle at t = 0 on the road [m].
        speed_controller: the driver's PI gains.
        speed_profile: target speed over time (default: constant at ``speed_kmh``).
    """

    speed_kmh: float = 20.0
    duration_s: float = 30.0
    steering: Steering = Steering()
    damper_mode: str = "passive"
    initial_current_a: float | None = None
    start_x_m: float = 1.0
    speed_controller: SpeedController = SpeedController()
    speed_profile: SpeedProfile = field(default_factory=SpeedProfile)

    def __post_init__(self) -> None:
        if not math.isfinite(self.speed_kmh) or self.speed_kmh < 0:
            raise ScenarioError(f"speed must be a finite number >= 0 km/h, got {self.speed_kmh}")
        if self.speed_kmh > 250:
            raise ScenarioError(f"speed {self.speed_kmh} km/h is beyond what this vehicle model covers (<= 250)")
        if not math.isfinite(self.duration_s) or self.duration_s <= 0:
            raise ScenarioError(f"duration must be a positive number of seconds, got {self.duration_s}")
        if self.damper_mode not in DAMPER_MODES:
            raise ScenarioError(f"unknown damper mode '{self.damper_mode}'; use one of {', '.join(DAMPER_MODES)}")
        start = self.speed_profile.start_kmh()
        if start is not None and abs(start - self.speed_kmh) > 1e-9:
            raise ScenarioError(f"speed profile '{self.speed_profile.name}' starts at {start:g} km/h but the car "
                                f"starts at {self.speed_kmh:g} km/h: make them equal")

    @property
    def speed_mps(self) -> float:
        return self.speed_kmh / 3.6

    @property
    def max_speed_kmh(self) -> float:
        """Highest target speed of the run (sizes the road)."""
        return self.speed_profile.max_kmh(self.speed_kmh)


@dataclass(frozen=True)
class SimConfig:
    """Integration and output rates.

    The kernel integrates with classic RK4 at ``internal_rate_hz``; sensors are
    produced at ``output_rate_hz`` (100 Hz by default, up to 1 kHz), which must
    divide the internal rate.
    """

    internal_rate_hz: float = 1000.0
    output_rate_hz: float = field(default_factory=lambda: default_contract().cycle_rate_hz)
    """Default: the DBC's cycle rate (GenMsgCycleTime), so records and frames share one clock."""

    def __post_init__(self) -> None:
        if not (0 < self.output_rate_hz <= 1000.0):
            raise ScenarioError(f"output rate must be within (0, 1000] Hz, got {self.output_rate_hz}")
        if self.internal_rate_hz < self.output_rate_hz:
            raise ScenarioError("the internal rate must be at least the output rate")
        ratio = self.internal_rate_hz / self.output_rate_hz
        if abs(ratio - round(ratio)) > 1e-9:
            raise ScenarioError(
                f"the output rate ({self.output_rate_hz} Hz) must divide the internal rate ({self.internal_rate_hz} Hz)"
            )

    @property
    def substeps(self) -> int:
        return round(self.internal_rate_hz / self.output_rate_hz)

    @property
    def dt_internal_s(self) -> float:
        return 1.0 / self.internal_rate_hz

    @property
    def dt_output_s(self) -> float:
        return 1.0 / self.output_rate_hz


@dataclass(frozen=True)
class PostRigInput:
    """A four-post shaker: road height under each tyre as a function of time.

    The vehicle stands still (speed 0) and each tyre follows its post directly,
    without enveloping: this is how the plant is checked against the analytic
    quarter-car transfer function.

    Attributes:
        time_s: sample times, strictly increasing, starting at or before 0.
        heights_m: shape (4, len(time_s)), posts FL, FR, RL, RR.
    """

    time_s: np.ndarray = field(repr=False)
    heights_m: np.ndarray = field(repr=False)
    name: str = "post-rig"

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=np.float64)
        h = np.asarray(self.heights_m, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ScenarioError("post-rig times must be a strictly increasing 1-D array")
        if h.shape != (4, t.size) or not np.all(np.isfinite(h)):
            raise ScenarioError(f"post-rig heights must be finite with shape (4, {t.size}), got {h.shape}")
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "heights_m", h)

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        """Post heights (4, len(t_s)) at the given times, linear between samples."""
        return np.stack([np.interp(t_s, self.time_s, self.heights_m[i]) for i in range(4)])

    @classmethod
    def sine(cls, frequency_hz: float, amplitude_m: float, duration_s: float, posts: tuple[int, ...] = (0, 1),
             rate_hz: float = 1000.0) -> PostRigInput:
        """A sine on the chosen posts (default: the front axle, in phase), zero elsewhere."""
        t = np.arange(0.0, duration_s + 2.0 / rate_hz, 1.0 / rate_hz)
        h = np.zeros((4, t.size))
        for p in posts:
            h[p] = amplitude_m * np.sin(2.0 * math.pi * frequency_hz * t)
        return cls(t, h, name=f"post-rig sine {frequency_hz:g} Hz")
