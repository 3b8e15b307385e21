"""What the ECU knows about the car: its calibration data set.

A real suspension ECU is flashed with the vehicle's geometry and the damper's
current range; it does not read the plant's parameters. These defaults are the
documented values of the reference vehicle (sprung-mass CoG 1.066 m behind the
front axle and 1.596 m ahead of the rear, track 1.62 m, damper 0.3-1.6 A,
passive-equivalent current 0.815 A), entered here as an ECU calibrator would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from functools import cached_property

from common.cli import off_or_at_least
from dbc.contract import default_contract
from ecu.errors import ControllerError

MIN_LAW_BIAS_TIME_S = 0.1
LAW_BIAS_TIME_WHY = "shorter would block the body motion itself"
law_bias_time_arg = off_or_at_least(MIN_LAW_BIAS_TIME_S, LAW_BIAS_TIME_WHY)
"""argparse type of every --law-bias-time: the rule of :attr:`EcuCalibration.law_bias_time_s`, checked as the
command line is read."""

@dataclass(frozen=True)
class EcuCalibration:
    """Geometry and actuator limits as flashed into the ECU (SI units)."""

    corner_x_m: tuple[float, float, float, float] = (1.066, 1.066, -1.596, -1.596)
    """Longitudinal lever arm of each corner from the IMU (at the sprung CoG), FL FR RL RR."""
    corner_y_m: tuple[float, float, float, float] = (0.81, -0.81, 0.81, -0.81)
    """Lateral lever arm of each corner (left positive)."""
    current_min_a: float = 0.3
    current_max_a: float = 1.6
    failsafe_current_a: float = 0.815
    """The damper current whose damping equals the passive reference (documented by the damper supplier)."""
    degraded_current_a: float = 0.7
    """The fixed comfort current of the DEGRADED state (sensor inputs lost, IMU fine); see ecu/supervisor.py."""
    heave_leak_time_s: float = 2.0
    """Time constant of the leaky integrator from vertical acceleration to heave velocity: long enough to
    pass the 1-1.5 Hz body modes, short enough that an accelerometer bias cannot wind it up."""
    law_bias_time_s: float = 0.0
    """Time constant of the DC blocker on the vertical acceleration before the law's heave integrator; 0
    (the default) = none. Why: an accelerometer bias b left after the vehicle's offset compensation holds
    the leaky integrator at b * heave_leak_time_s (2 mg: 0.04 m/s), a constant body velocity the skyhook
    acts on; with the blocker the offset decays with this time constant. Only the law's body velocity:
    the quarter-car filter that feeds the virtual sensor keeps its own integrator, as it was trained."""
    cycle_s: float = field(default_factory=lambda: 1.0 / default_contract().cycle_rate_hz)
    """Control period [s]; default: the DBC's cycle time (GenMsgCycleTime)."""
    wheel_rolling_radius_m: float = 0.36
    """Rolling radius of the tyres: wheel speed [rad/s] times this is the car's speed [m/s]."""
    current_rate_limit_a_per_s: float = 60.0
    """Largest change of a commanded current per second: 0.6 A per 10 ms cycle, about what the 10 ms valve
    can follow; it keeps a switching law from commanding steps the coil driver would only smear."""

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in vals):
                raise ControllerError(f"ECU calibration '{f.name}' must be finite numbers, got {v!r}")
        if not 0 < self.current_min_a < self.current_max_a:
            raise ControllerError("ECU calibration: need 0 < current_min_a < current_max_a")
        for name in ("failsafe_current_a", "degraded_current_a"):
            if not self.current_min_a <= getattr(self, name) <= self.current_max_a:
                raise ControllerError(f"ECU calibration: {name} must lie within the current range")
        if self.law_bias_time_s != 0 and self.law_bias_time_s < MIN_LAW_BIAS_TIME_S:
            raise ControllerError(f"ECU calibration: law_bias_time_s must be 0 (no DC blocker) or at least "
                                  f"{MIN_LAW_BIAS_TIME_S:g} s ({LAW_BIAS_TIME_WHY}), got {self.law_bias_time_s!r}")
        if min(self.heave_leak_time_s, self.cycle_s, self.current_rate_limit_a_per_s, self.wheel_rolling_radius_m) <= 0:
            raise ControllerError("ECU calibration: heave_leak_time_s, cycle_s, current_rate_limit_a_per_s and "
                                  "wheel_rolling_radius_m must be positive")

    @cached_property
    def heave_leak_factor(self) -> float:
        """lambda = exp(-cycle_s / heave_leak_time_s) of the leaky heave integrator."""
        return math.exp(-self.cycle_s / self.heave_leak_time_s)

    @cached_property
    def law_bias_factor(self) -> float:
        """mu = exp(-cycle_s / law_bias_time_s) of the law's DC blocker; 1.0 when there is none."""
        return math.exp(-self.cycle_s / self.law_bias_time_s) if self.law_bias_time_s > 0 else 1.0
