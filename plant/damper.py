"""The semi-active damper: force from suspension velocity and solenoid current.

The damper's range is fixed here, before any controller exists, so no control
law can be flattered by a damper tuned to it. Passive mode is not part of this
map: it is exactly Table 2.1's linear damping (the reference system).

Force law (per axle; v = compression velocity zu_dot - zs_dot [m/s], force
positive pushes the body up):

    s      = clip((I - I_min) / (I_max - I_min), 0, 1)      normalised current
    c(I)   = c_soft + (c_hard - c_soft) * s**gamma         [N s/m]
    g(v)   = v                                   for |v| <= v_knee
           = sign(v) (v_knee + r (|v| - v_knee))  above it  (digressive valve)
    F(v,I) = c(I) * g(v)   (compression scaled by ``compression_ratio``)

Range: 0.3-1.6 A (a production CDC module, REFERENCES.md). Soft and hard ends
are 0.4x and 2.4x the passive Table 2.1 coefficient (front 1000-6000 N s/m,
rear 1200-7200 N s/m), a soft/hard ratio of 6, usual for continuously
variable dampers. The valve follows the commanded current with a first-order
lag of 10 ms (Tenneco CES, REFERENCES.md). The fail-safe current is the one
whose low-speed coefficient equals the passive damping: 0.815 A for these
defaults, on both axles.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numba
import numpy as np

from plant.errors import ParameterError


@dataclass(frozen=True)
class DamperMap:
    """Force-velocity-current map of the semi-active dampers."""

    current_min_a: float = 0.3
    """Lowest solenoid current (softest)."""
    current_max_a: float = 1.6
    """Highest solenoid current (hardest)."""
    soft_front_nspm: float = 1000.0
    """Front low-speed coefficient at the lowest current."""
    hard_front_nspm: float = 6000.0
    """Front low-speed coefficient at the highest current."""
    soft_rear_nspm: float = 1200.0
    hard_rear_nspm: float = 7200.0
    current_exponent: float = 1.3
    """gamma: the valve's coefficient grows faster than linearly with current."""
    knee_velocity_mps: float = 0.25
    """Blow-off knee of the digressive valve."""
    knee_slope_ratio: float = 0.6
    """Slope above the knee relative to below it."""
    compression_ratio: float = 1.0
    """Compression force relative to rebound force at the same speed and current."""
    lag_s: float = 0.010
    """First-order time constant of the valve current."""

    def validate(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or v <= 0:
                raise ParameterError(f"damper parameter '{f.name}' must be a positive finite number, got {v!r}")
        if self.current_max_a <= self.current_min_a:
            raise ParameterError("damper parameters: current_max_a must exceed current_min_a")
        if self.hard_front_nspm <= self.soft_front_nspm or self.hard_rear_nspm <= self.soft_rear_nspm:
            raise ParameterError("damper parameters: the hard coefficient must exceed the soft one on each axle")

    @classmethod
    def from_mapping(cls, values: Mapping[str, object]) -> DamperMap:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ParameterError(f"unknown damper parameter(s) {', '.join(unknown)}")
        try:
            m = cls(**values)  # type: ignore[arg-type]
        except TypeError as exc:
            raise ParameterError(str(exc)) from None
        m.validate()
        return m

    def axle_coefficients(self, rear: bool) -> tuple[float, float]:
        """(soft, hard) low-speed coefficients of one axle [N s/m]."""
        return (self.soft_rear_nspm, self.hard_rear_nspm) if rear else (self.soft_front_nspm, self.hard_front_nspm)

    def force_n(self, velocity_mps: np.ndarray | float, current_a: np.ndarray | float, rear: bool) -> np.ndarray:
        """Damper force [N] at compression velocity v [m/s] and valve current I [A] (vectorised)."""
        soft, hard = self.axle_coefficients(rear)
        v, i = np.broadcast_arrays(np.asarray(velocity_mps, dtype=np.float64),
                                   np.asarray(current_a, dtype=np.float64))
        out = np.empty(v.shape)
        for idx in np.ndindex(out.shape):
            out[idx] = damper_force(float(v[idx]), float(i[idx]), soft, hard, self.current_min_a, self.current_max_a,
                                    self.current_exponent, self.knee_velocity_mps, self.knee_slope_ratio,
                                    self.compression_ratio)
        return out

    def current_for_coefficient(self, coefficient_nspm: float, rear: bool) -> float:
        """The current whose low-speed coefficient is ``coefficient_nspm`` (clamped to the range)."""
        soft, hard = self.axle_coefficients(rear)
        s = min(max((coefficient_nspm - soft) / (hard - soft), 0.0), 1.0) ** (1.0 / self.current_exponent)
        return self.current_min_a + s * (self.current_max_a - self.current_min_a)


@numba.njit(cache=True, inline="always")
def damper_force(v: float, current: float, soft: float, hard: float, i_min: float, i_max: float,
                 gamma: float, v_knee: float, knee_ratio: float, compression_ratio: float) -> float:
    """Semi-active damper force [N]; the one implementation both the kernel and Python use."""
    s = (current - i_min) / (i_max - i_min)
    if s < 0.0:
        s = 0.0
    elif s > 1.0:
        s = 1.0
    c = soft + (hard - soft) * s**gamma
    av = abs(v)
    g = av if av <= v_knee else v_knee + knee_ratio * (av - v_knee)
    if v < 0.0:
        return -c * g
    return c * g * compression_ratio
