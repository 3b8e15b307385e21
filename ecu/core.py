"""One ECU control cycle as a pure step: decoded signals in, damper command out.

The node runner (``ecu.node``) owns the bus, the clock and the frame checks;
this module only computes. That keeps a lock-step run exact: the in-process
closed loop of the rig calls the very same ``EcuCore.cycle`` as the ECU process.

Cycle: features -> virtual sensor (4 unsprung velocities) -> body velocity at
each corner from the IMU -> control law -> currents clamped to the damper range
and rate-limited.
If an input the cycle needs is missing, the ECU commands the fail-safe current.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ecu.body_velocity import HeaveState, corner_body_velocity, update_heave
from ecu.calibration import EcuCalibration
from ecu.controllers import ControlInputs, make_controller
from ecu.virtual_sensor import VirtualSensor

ORACLE_SIGNALS = ("zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr")
BODY_SIGNALS = ("accel_z", "roll_rate", "pitch_rate")


class EcuState(enum.IntEnum):
    """Values of ECU_STATUS.state (see the DBC)."""

    INIT = 0
    ACTIVE = 1
    DEGRADED = 2
    FAILSAFE = 3


class Fault(enum.IntFlag):
    """Bits of ECU_STATUS.fault_flags (see the DBC comment)."""

    INPUT_TIMEOUT = 1 << 0
    CRC = 1 << 1
    COUNTER = 1 << 2
    LENGTH = 1 << 3
    RANGE = 1 << 4
    VS_INVALID = 1 << 5
    MODEL_MISSING = 1 << 6
    OVERRUN = 1 << 7


class CommandMode(enum.IntEnum):
    """Values of ECU_DAMPER_CMD.mode."""

    CURRENT = 0
    FAILSAFE = 1


NO_FAULT = Fault(0)


@dataclass(frozen=True)
class CycleOutput:
    currents_a: np.ndarray
    mode: CommandMode
    estimates_mps: np.ndarray
    estimates_valid: np.ndarray
    state: EcuState
    faults: Fault


class EcuCore:
    """The ECU's computation with its only state: the heave integrator."""

    def __init__(self, sensor: VirtualSensor | None, controller: str = "passive",
                 params: Mapping[str, float] | None = None, cal: EcuCalibration | None = None,
                 oracle: bool = False) -> None:
        self.sensor = sensor
        self.cal = cal or EcuCalibration()
        self.controller_name = controller
        self.controller = make_controller(controller, params, self.cal)
        self.oracle = oracle
        self.heave = HeaveState()
        self.state = EcuState.INIT
        self._prev: tuple[float, float, np.ndarray] | None = None  # roll rate, pitch rate, zu_dot of last cycle
        self._last_currents = np.full(4, self.cal.failsafe_current_a)

    @property
    def required_signals(self) -> tuple[str, ...]:
        names = list(BODY_SIGNALS)
        if self.sensor is not None:
            names += [n for n in self.sensor.input_names if n not in names]
        if self.oracle:
            names += list(ORACLE_SIGNALS)
        return tuple(names)

    def failsafe(self, faults: Fault) -> CycleOutput:
        self._last_currents = np.full(4, self.cal.failsafe_current_a)
        self.state = EcuState.FAILSAFE if self.state != EcuState.INIT else EcuState.INIT
        return CycleOutput(np.full(4, self.cal.failsafe_current_a), CommandMode.FAILSAFE, np.full(4, np.nan),
                           np.zeros(4, dtype=bool), self.state, faults | Fault.INPUT_TIMEOUT)

    def _accelerations(self, signals: Mapping[str, float | None], zu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body acceleration above each wheel (heave plus differentiated rates) and wheel acceleration."""
        p, q = float(signals["roll_rate"]), float(signals["pitch_rate"])  # type: ignore[arg-type]
        dt = self.cal.cycle_s
        if self._prev is None:
            p_dot = q_dot = 0.0
            zu_ddot = np.zeros(4)
        else:
            p_dot, q_dot = (p - self._prev[0]) / dt, (q - self._prev[1]) / dt
            zu_ddot = np.where(np.isfinite(zu - self._prev[2]), (zu - self._prev[2]) / dt, 0.0)
        self._prev = (p, q, zu.copy())
        x, y = np.asarray(self.cal.corner_x_m), np.asarray(self.cal.corner_y_m)
        return float(signals["accel_z"]) + y * p_dot - x * q_dot, zu_ddot  # type: ignore[arg-type]

    def cycle(self, signals: Mapping[str, float | None], faults: Fault = NO_FAULT) -> CycleOutput:
        """Compute one command from the latest decoded signals (None = missing)."""
        if any(signals.get(n) is None for n in self.required_signals):
            return self.failsafe(faults)
        self.heave = update_heave(self.heave, float(signals["accel_z"]), self.cal)  # type: ignore[arg-type]
        zs_dot = corner_body_velocity(self.heave.velocity_mps, float(signals["roll_rate"]),  # type: ignore[arg-type]
                                      float(signals["pitch_rate"]), self.cal)  # type: ignore[arg-type]
        if self.sensor is not None:
            est = self.sensor.estimate(self.sensor.features(signals))
            estimates, valid = est.zu_dot, est.valid
        else:
            estimates, valid = np.full(4, np.nan), np.zeros(4, dtype=bool)
            faults |= Fault.MODEL_MISSING
        if self.oracle:
            zu = np.array([float(signals[n]) for n in ORACLE_SIGNALS])  # type: ignore[arg-type]
            zu_valid = np.ones(4, dtype=bool)
        else:
            zu, zu_valid = estimates, valid
        if self.sensor is not None and not np.all(valid):
            faults |= Fault.VS_INVALID
        zs_ddot, zu_ddot = self._accelerations(signals, zu)
        wanted = self.controller(ControlInputs(zs_dot=zs_dot, zu_dot=zu, zu_valid=zu_valid, zs_ddot=zs_ddot,
                                               zu_ddot=zu_ddot))
        step = self.cal.current_rate_limit_a_per_s * self.cal.cycle_s
        currents = np.clip(wanted, self._last_currents - step, self._last_currents + step)
        self._last_currents = currents
        self.state = EcuState.ACTIVE if not (faults & Fault.VS_INVALID) else EcuState.DEGRADED
        return CycleOutput(currents, CommandMode.CURRENT, estimates, valid, self.state, faults)
