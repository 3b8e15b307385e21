"""The closed-loop driver: a lane keeper that steers onto a reference path, and the speed target.

Control law: pure pursuit in its linearised, preview-point form, with a prediction
(derivative) term and a neuromuscular lag. The driver looks at the point a preview
distance ``L_d`` ahead of the rear axle along the car's heading, extrapolates it
``T_d`` along that point's velocity (to first order ``e_p + T_d de_p/dt``: a PD on
the preview error, whose rate part carries the yaw rate), measures how far left of
the path it lies (``e``), and asks for the road-wheel angle

    delta = atan(-2 L e / L_d^2),   L_d = max(min_preview_m, |u| T_p)

which the arm delivers through a first-order lag ``lag_s``.

Why this law and these gains. For a kinematic single-track car (rear axle moving
along its heading) with lateral error e and heading error psi, e' = V psi,
psi' = V delta / L, and the extrapolated point's error is, to first order,
e + (L_d + V T_d) psi + T_d L_d psi', so

    e'' + b (T_p + T_d) e' + b e = 0,   b = 2 / (T_p (T_p + 2 T_d))      (L_d = V T_p)

at every speed; without prediction (T_d = 0) that is plain pure pursuit,
omega_n = sqrt(2) / T_p and zeta = 0.71. The gains T_p = T_d = 0.3 s give
omega_n = 2.7 rad/s (0.43 Hz) and zeta = 0.82; below 60 km/h the 5 m minimum
preview takes over (T_p = 0.9 s at 20 km/h: 1.2 rad/s, zeta 0.73) and keeps the
gain finite at standstill. Up to about 10 km/h the car is kinematic and a lateral
step follows these numbers to a few per cent (tests/test_plant_driving.py); faster,
the tyres' slip and relaxation add lag. The hardest case set the bandwidth: on the
fatigue road at 80 km/h the tyres leave the road some 90 times a second between them,
and the heading kicks this gives (0.1-1 Hz) let a 1 s plain pure pursuit (0.23 Hz)
wander 9 cm; these gains hold it to 4 cm, and a 10 cm step at 80 km/h settles in 1.5 s
with about 10 % overshoot. The prediction term is what makes the short preview
stable at speed: plain pure pursuit with a 0.3 s preview overshoots 54 % at 60 km/h. The
0.1 s lag is a human arm's: it keeps the road-induced yaw-rate jitter the
prediction term picks up off the steering-wheel channel (on the fatigue road at
20 km/h it halves the peak steering rate, to 200 deg/s) at a cost of 15 deg of
phase at crossover. On a curve of curvature k the preview point of a car on the
path falls about k L_d^2 / 2 outside it, so the same law steers about atan(L k),
the kinematic steady-state angle, without a separate feed-forward (this car is
close to neutral steer: the same cornering stiffness per load front and rear); on
the 40 m circle it tracks within 3 cm up to 40 km/h.

The driver samples the state at the start of every output period (10 ms, far
faster than a human's 0.2 s reaction, so nothing is lost by sampling) and ramps the
steering-wheel angle linearly over the period to the new command; the rate channel
is that ramp's slope, so angle and rate agree exactly. A steering-wheel rate limit
(800 deg/s, a fast human hand) and lock (540 deg) bound what it asks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from plant import layout as L
from plant.errors import ScenarioError
from plant.speed_profile import SpeedProfile
from plant.vehicle_params import VehicleParams


class ReferencePath(Protocol):
    def lateral_error_m(self, x_m: float, y_m: float) -> float: ...

    def update(self, x_m: float, y_m: float) -> None: ...

    def reset(self) -> None: ...


@dataclass(frozen=True)
class LaneKeeper:
    """Gains and limits of the lane keeper (see the module docstring for why these values)."""

    preview_time_s: float = 0.3
    min_preview_m: float = 5.0
    prediction_time_s: float = 0.3
    lag_s: float = 0.1
    max_wheel_angle_deg: float = 540.0
    max_wheel_rate_deg_s: float = 800.0

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) and v >= 0 for v in (self.prediction_time_s, self.lag_s)):
            raise ScenarioError("lane keeper prediction time and lag must be finite numbers >= 0")
        values = (self.preview_time_s, self.min_preview_m, self.max_wheel_angle_deg, self.max_wheel_rate_deg_s)
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise ScenarioError("lane keeper preview time, minimum preview, lock and rate limit must be positive")

    def preview_m(self, speed_mps: float) -> float:
        return max(self.min_preview_m, abs(speed_mps) * self.preview_time_s)

    def road_wheel_angle_rad(self, x: np.ndarray, path: ReferencePath, wheelbase_m: float,
                             cog_to_rear_m: float) -> float:
        """The road-wheel angle the driver wants in state ``x`` (layout of :mod:`plant.layout`)."""
        c, s = math.cos(x[L.S_PSI]), math.sin(x[L.S_PSI])
        ld = self.preview_m(x[L.S_U])
        arm = ld - cog_to_rear_m  # the preview point, a body-fixed point this far ahead of the CoG
        px = x[L.S_X] + arm * c
        py = x[L.S_Y] + arm * s
        path.update(px, py)
        h = self.prediction_time_s
        if h > 0.0:  # where the preview point will be in h: e + h de/dt to first order
            vx, vy = x[L.S_U], x[L.S_V] + arm * x[L.S_R]
            px, py = px + h * (vx * c - vy * s), py + h * (vx * s + vy * c)
        e = path.lateral_error_m(px, py)
        return math.atan(-2.0 * wheelbase_m * e / (ld * ld))


class InLoopDriver:
    """What the driver does in one output period: the steering ramp and the speed target.

    Built by the simulator for one run; ``reset`` returns it to t = 0 (wheel straight,
    path state cleared). ``path`` None = open-loop steering (the simulator's programme);
    a constant ``speed_profile`` = no speed target (the kernel keeps the scenario's).
    """

    def __init__(self, path: ReferencePath | None, keeper: LaneKeeper, speed_profile: SpeedProfile,
                 vehicle: VehicleParams) -> None:
        self.path = path
        self.keeper = keeper
        self.speed_profile = speed_profile
        self._geometry = (vehicle.wheelbase_m, vehicle.cog_to_rear_m)
        self._ratio = vehicle.steering_ratio
        self.wheel_angle_rad = 0.0
        self._wanted_rad = 0.0

    def reset(self) -> None:
        self.wheel_angle_rad = 0.0
        self._wanted_rad = 0.0
        if self.path is not None:
            self.path.reset()

    def steering(self, x: np.ndarray, n_sub: int, period_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Steering-wheel angle [rad] at the period's n_sub + 1 internal step boundaries, and its rate."""
        assert self.path is not None
        k = self.keeper
        wanted = self._ratio * k.road_wheel_angle_rad(x, self.path, *self._geometry)
        if k.lag_s > 0.0:  # the arm's first-order lag, exact for a command held over the period
            self._wanted_rad += (wanted - self._wanted_rad) * -math.expm1(-period_s / k.lag_s)
            wanted = self._wanted_rad
        lock = math.radians(k.max_wheel_angle_deg)
        step = math.radians(k.max_wheel_rate_deg_s) * period_s
        start = self.wheel_angle_rad
        end = min(lock, max(-lock, start + min(step, max(-step, wanted - start))))
        self.wheel_angle_rad = end
        angle = start + (end - start) * np.arange(n_sub + 1) / n_sub
        angle[-1] = end  # exactly where the next period's ramp starts
        return angle, np.full(n_sub + 1, (end - start) / period_s)

    def speed_target(self, t_mid_s: float) -> tuple[float, float] | None:
        """Target speed [m/s] and the feed-forward acceleration [m/s^2] for the period around ``t_mid_s``.

        None for a constant profile: the kernel keeps the scenario's speed and no feed-forward.
        """
        p = self.speed_profile
        return None if p.is_constant else (p.target_mps(t_mid_s), p.target_accel_mps2(t_mid_s))
