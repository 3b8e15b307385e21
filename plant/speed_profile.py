"""Speed profiles: the target speed the driver's PI speed holder follows over time.

A profile is a table of (time, speed) points, linearly interpolated and held at
its ends; the empty table is today's constant speed (the scenario's speed), which
the simulator keeps bit-identical by never touching the kernel's target. Accelerate
and brake are tables built from the scenario's start speed. The simulator hands the
target to the kernel once per output period (10 ms), sampled at the middle of the
period: a staircase with 10 ms steps, far faster than the speed loop (1 rad/s).
With it goes the table's slope, the target acceleration, which the speed holder
feeds forward (drive force m a_target): a PI alone follows a ramp with a lag
that it then overshoots at the ramp's end (braking to standstill from 60 km/h it
would reverse at 4 km/h); with the feed-forward it tracks within 0.15 km/h. The
speed holder has no parking brake: braking to a stop it rolls back at up to
0.1 km/h for a fraction of a second before it holds the car still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.errors import ScenarioError
from plant.time_table import read_time_table

MAX_SPEED_KMH = 250.0
ACCELERATE_MPS2 = 2.0
"""Default acceleration: about 0.2 g, a brisk but ordinary SUV acceleration, well inside tyre grip."""
BRAKE_MPS2 = 4.0
"""Default deceleration: about 0.4 g, firm service braking short of an ABS stop."""
CHANGE_AT_S = 2.0
"""Accelerate and brake hold the start speed this long first, so the ride settles from t = 0."""


@dataclass(frozen=True)
class SpeedProfile:
    """Target speed table; empty = constant at the scenario's speed.

    Attributes:
        time_s: strictly increasing times [s], the first at 0.
        speed_kmh: target speeds [km/h], 0 .. 250.
        name: what it is, for metadata and messages (``constant``, ``accelerate``, ``brake``, a file name).
    """

    time_s: tuple[float, ...] = ()
    speed_kmh: tuple[float, ...] = ()
    name: str = "constant"

    def __post_init__(self) -> None:
        t = np.asarray(self.time_s, dtype=float)
        v = np.asarray(self.speed_kmh, dtype=float)
        if t.shape != v.shape or t.size == 1:
            raise ScenarioError("a speed profile needs at least two (time, speed) pairs of equal length")
        if t.size == 0:
            return
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))) or np.any(np.diff(t) <= 0) or t[0] != 0.0:
            raise ScenarioError("speed profile times must be finite, strictly increasing and start at 0 s")
        if np.any(v < 0) or np.any(v > MAX_SPEED_KMH):
            raise ScenarioError(f"speed profile speeds must lie within 0..{MAX_SPEED_KMH:g} km/h")

    @property
    def is_constant(self) -> bool:
        return len(self.time_s) == 0

    def target_mps(self, t_s: float) -> float:
        """Target speed [m/s] at time ``t_s`` (only for a table)."""
        return float(np.interp(t_s, self.time_s, self.speed_kmh)) / 3.6

    def target_accel_mps2(self, t_s: float) -> float:
        """The table's slope [m/s^2] at ``t_s`` (0 outside the table and when constant)."""
        t = self.time_s
        if not t or t_s < t[0] or t_s >= t[-1]:
            return 0.0
        k = int(np.searchsorted(t, t_s, side="right")) - 1
        return (self.speed_kmh[k + 1] - self.speed_kmh[k]) / 3.6 / (t[k + 1] - t[k])

    def start_kmh(self) -> float | None:
        """Speed at t = 0 (None when constant: then the scenario's speed)."""
        return None if self.is_constant else float(self.speed_kmh[0])

    def max_kmh(self, scenario_kmh: float) -> float:
        """Highest target over the run: what sizes the road."""
        return max(scenario_kmh, *self.speed_kmh) if self.speed_kmh else scenario_kmh

    @classmethod
    def ramp(cls, name: str, start_kmh: float, to_kmh: float, rate_mps2: float,
             at_s: float = CHANGE_AT_S) -> SpeedProfile:
        """Hold ``start_kmh`` until ``at_s``, then change at ``rate_mps2`` to ``to_kmh`` and hold it."""
        if not (math.isfinite(rate_mps2) and rate_mps2 > 0):
            raise ScenarioError(f"{name}: the rate must be a positive number of m/s^2, got {rate_mps2}")
        if not (math.isfinite(at_s) and at_s > 0):
            raise ScenarioError(f"{name}: the change must start after t = 0, got {at_s} s")
        if name == "accelerate" and not to_kmh > start_kmh:
            raise ScenarioError(f"accelerate: the final speed ({to_kmh:g} km/h) must exceed the start speed "
                                f"({start_kmh:g} km/h)")
        if name == "brake" and not to_kmh < start_kmh:
            raise ScenarioError(f"brake: the final speed ({to_kmh:g} km/h) must be below the start speed "
                                f"({start_kmh:g} km/h)")
        ramp_s = abs(to_kmh - start_kmh) / 3.6 / rate_mps2
        return cls((0.0, at_s, at_s + ramp_s), (start_kmh, start_kmh, to_kmh), name)

    @classmethod
    def accelerate(cls, start_kmh: float, to_kmh: float | None = None,
                   rate_mps2: float = ACCELERATE_MPS2) -> SpeedProfile:
        """From ``start_kmh`` up to ``to_kmh`` (default 30 km/h more) at ``rate_mps2``."""
        return cls.ramp("accelerate", start_kmh, start_kmh + 30.0 if to_kmh is None else to_kmh, rate_mps2)

    @classmethod
    def brake(cls, start_kmh: float, to_kmh: float | None = None, rate_mps2: float = BRAKE_MPS2) -> SpeedProfile:
        """From ``start_kmh`` down to ``to_kmh`` (default standstill) at ``rate_mps2``."""
        return cls.ramp("brake", start_kmh, 0.0 if to_kmh is None else to_kmh, rate_mps2)


def load_speed_csv(path: str | Path) -> SpeedProfile:
    """A speed table from a CSV file with header ``time_s,speed_kmh`` (the first time 0)."""
    path, t, v = read_time_table(path, "speed_kmh", "speed profile", min_rows=2)
    try:
        return SpeedProfile(t, v, path.name)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
