"""One ECU control cycle as a pure step: decoded signals in, damper command out.

The node runner (``ecu.node``) owns the bus, the clock and the frame checks;
this module only computes. That keeps a lock-step run exact: the in-process
closed loop of the rig calls the very same ``EcuCore.cycle`` as the ECU process.

Cycle: features -> virtual sensor (4 unsprung velocities) -> body velocity at
each corner from the IMU -> control law -> currents clamped to the damper range
and rate-limited.
Inputs are checked for plausibility (ecu/plausibility.py) and the supervisor
(ecu/supervisor.py) picks the law: the control law (ACTIVE), a fixed comfort
current (DEGRADED: the virtual sensor's inputs or output are unusable), or the
fail-safe current (FAILSAFE: the IMU body signals are unusable). Where the law's setting carries a speed
domain (ecu/law_domain.py) and the car is outside it, an ACTIVE or DEGRADED ECU commands the damper's own
passive-equivalent setting instead of the law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ecu.body_velocity import HeaveState, corner_body_velocity, corner_values, update_blocked_heave
from ecu.calibration import EcuCalibration
from ecu.controllers import ControlInputs, make_controller
from ecu.derived_inputs import DerivedInputs, filter_calibration, is_derived, wheel_speed_mps
from ecu.domain_guard import DomainGuard, GuardConfig, TrainingDomain, law_policy
from ecu.law_domain import SpeedDomainState, split_domain
from ecu.plausibility import EstimatePlausibility, PlausibilityConfig, SignalPlausibility
from ecu.status_flags import NO_FAULT, CommandMode, EcuState, Fault
from ecu.supervisor import Supervisor, SupervisorConfig
from ecu.virtual_sensor import VirtualSensor

__all__ = ["BODY_SIGNALS", "NO_FAULT", "ORACLE_SIGNALS", "CommandMode", "CycleOutput", "EcuCore", "EcuState", "Fault"]

ORACLE_SIGNALS = ("zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr")
BODY_SIGNALS = ("accel_z", "roll_rate", "pitch_rate")


@dataclass(frozen=True)
class CycleOutput:
    currents_a: np.ndarray
    mode: CommandMode
    estimates_mps: np.ndarray
    estimates_valid: np.ndarray
    state: EcuState
    faults: Fault


class EcuCore:
    """The ECU's computation and its state: heave integrator, plausibility history, supervisor."""

    def __init__(self, sensor: VirtualSensor | None, controller: str = "passive",
                 params: Mapping[str, float] | None = None, cal: EcuCalibration | None = None,
                 oracle: bool = False, supervisor: SupervisorConfig | None = None,
                 plausibility: PlausibilityConfig | None = None, guard: GuardConfig | bool = True) -> None:
        self.sensor = sensor
        self.cal = cal or EcuCalibration()
        if sensor is not None:
            sensor.run_at(self.cal.cycle_s)  # its window keeps the time base it was trained at
        self.controller_name = controller
        self.controller = make_controller(controller, params, self.cal)
        domain = split_domain(params)[1]
        self.law_speed = SpeedDomainState(domain, self.cal.cycle_s) if domain.bounded else None
        """The law's speed domain (ecu/law_domain.py), None where its setting has none."""
        self.oracle = oracle
        self.heave = HeaveState()
        self.supervisor = Supervisor(supervisor)
        self._required = self.required_signals
        self.signal_check = SignalPlausibility(self._required, plausibility)
        self.estimate_check = EstimatePlausibility(plausibility)
        self._needs_zu = controller != "passive"  # every other law uses the unsprung velocity
        self._body = frozenset(BODY_SIGNALS)
        self._sensor_inputs = frozenset(n for n in sensor.input_names if not is_derived(n)) if sensor else frozenset()
        self.derived = DerivedInputs(sensor.input_names if sensor is not None else (), self.cal,
                                     filter_calibration(sensor.metadata) if sensor is not None else None)
        self.guard: DomainGuard | None = None
        if sensor is not None and guard is not False and not oracle:  # the oracle's estimate is not used
            self.guard = DomainGuard(TrainingDomain.from_metadata(sensor.metadata), sensor.input_names,
                                     guard if isinstance(guard, GuardConfig) else None, self.cal,
                                     policy=law_policy(controller))
        self._oracle_inputs = frozenset(ORACLE_SIGNALS)
        self._prev: tuple[float, float, np.ndarray] | None = None  # roll rate, pitch rate, zu_dot of last cycle
        self._last_currents = np.full(4, self.cal.failsafe_current_a)
        self._untrusted = False  # DEGRADED because of the domain guard (until ACTIVE again)
        self._last_inputs: ControlInputs | None = None  # the law's inputs of the last cycle it ran (for warm)

    def warm(self) -> None:
        """Run the network and the law once on the last cycle's inputs, results thrown away, no state changed
        (the node calls it just before a periodic cycle is due: :mod:`ecu.cycle_warmup`)."""
        if self.sensor is not None:
            self.sensor.warm()
        if self._last_inputs is not None:
            self.controller(self._last_inputs)  # a law is a pure function of its inputs

    @property
    def state(self) -> EcuState:
        return self.supervisor.state

    @property
    def required_signals(self) -> tuple[str, ...]:
        names = list(BODY_SIGNALS)
        if self.sensor is not None:
            names += [n for n in self.sensor.input_names if n not in names and not is_derived(n)]
        if self.oracle:
            names += list(ORACLE_SIGNALS)
        return tuple(names)

    def _accelerations(self, signals: Mapping[str, float | None], zu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Body acceleration above each wheel (heave plus differentiated rates) and wheel acceleration."""
        # four corners on Python floats: the array version's numbers at a fraction of its call overhead
        p, q = float(signals["roll_rate"]), float(signals["pitch_rate"])  # type: ignore[arg-type]
        dt = self.cal.cycle_s
        z = zu.tolist()
        if self._prev is None:
            p_dot = q_dot = 0.0
            zu_ddot = [0.0, 0.0, 0.0, 0.0]
        else:
            p_dot, q_dot = (p - self._prev[0]) / dt, (q - self._prev[1]) / dt
            zu_ddot = [(a - b) / dt if math.isfinite(a - b) else 0.0 for a, b in zip(z, self._prev[2], strict=True)]
        self._prev = (p, q, z)
        acc = corner_values(float(signals["accel_z"]), p_dot, q_dot, self.cal)  # type: ignore[arg-type]
        return np.array(acc), np.array(zu_ddot)

    def _rate_limited(self, wanted: np.ndarray) -> np.ndarray:
        step = self.cal.current_rate_limit_a_per_s * self.cal.cycle_s
        currents = np.array([min(max(w, last - step), last + step)  # np.clip's numbers on floats
                             for w, last in zip(wanted.tolist(), self._last_currents.tolist(), strict=True)])
        self._last_currents = currents
        return currents

    def cycle(self, signals: Mapping[str, float | None], faults: Fault = NO_FAULT) -> CycleOutput:
        """Compute one command from the latest usable signals (None = missing or invalid)."""
        missing = {n for n in self._required if signals.get(n) is None}
        implausible = self.signal_check.check(signals)
        if implausible:
            faults |= Fault.PLAUSIBILITY
        if missing and not faults & (Fault.INPUT_TIMEOUT | Fault.MESSAGE_INVALID):
            faults |= Fault.INPUT_TIMEOUT  # in-process callers pass None for an input they lost
        unusable = missing | implausible
        body_ok = not unusable & self._body
        estimates, valid = np.full(4, np.nan), np.zeros(4, dtype=bool)
        out_of_domain = False
        zs_dot = np.zeros(4)
        if body_ok:
            self.heave = update_blocked_heave(self.heave, float(signals["accel_z"]), self.cal)  # type: ignore[arg-type]
            zs_dot = corner_body_velocity(self.heave.velocity_mps, float(signals["roll_rate"]),  # type: ignore[arg-type]
                                          float(signals["pitch_rate"]), self.cal)  # type: ignore[arg-type]
        else:
            # the integrator restarts when the IMU is back; the DC blocker keeps its mean, an estimate of the
            # accelerometer's bias, which a dropout does not change (from zero it would pass the bias again)
            self.heave, self._prev = HeaveState(0.0, self.heave.accel_mean_mps2), None
        if self.sensor is None:
            faults |= Fault.MODEL_MISSING
        elif not unusable & self._sensor_inputs:
            if self.derived:  # what the ECU knows itself: its last command, the quarter-car filter
                signals = {**signals, **self.derived.update(signals, self._last_currents)}
            est = self.sensor.estimate(self.sensor.features(signals))
            if self.derived:
                self.derived.record(est.zu_dot)  # the wheelbase preview's history (ecu/wheelbase_preview.py)
            estimates = est.zu_dot
            valid = self.estimate_check.check(est.zu_dot, est.valid)
            out_of_domain = self.guard is not None and not self.guard.check(signals, est.zu_dot)
        else:
            self.sensor.reset()
            self.derived.reset()
            if self.guard is not None:
                self.guard.reset()
            self.estimate_check.reset()
        if self.sensor is not None and not valid.all():
            faults |= Fault.VS_INVALID
        if out_of_domain:  # a valid-looking estimate the guard does not trust: not used, its own flag
            faults |= Fault.VS_OUT_OF_DOMAIN
            valid = np.zeros(4, dtype=bool)
        if self.oracle:
            oracle_ok = not unusable & self._oracle_inputs
            zu = np.array([float(signals[n]) if oracle_ok else np.nan for n in ORACLE_SIGNALS])  # type: ignore[arg-type]
            zu_valid = np.full(4, oracle_ok)
        else:
            zu, zu_valid = estimates, valid
        needs_zu = self._needs_zu
        if not body_ok or (needs_zu and self.sensor is None and not self.oracle):
            candidate = EcuState.FAILSAFE
        elif not needs_zu or zu_valid.all():
            candidate = EcuState.ACTIVE
        else:
            candidate = EcuState.DEGRADED
        state = self.supervisor.update(candidate)
        if state in (EcuState.INIT, EcuState.FAILSAFE):
            self._last_currents = np.full(4, self.cal.failsafe_current_a)
            return CycleOutput(self._last_currents.copy(), CommandMode.FAILSAFE, estimates, valid, state, faults)
        if out_of_domain:
            self._untrusted = True
        elif state != EcuState.DEGRADED:
            self._untrusted = False
        if state == EcuState.DEGRADED and self._untrusted:
            # an untrusted sensor gets exactly the reference car's damping, nothing softer: the damper's own
            # passive-equivalent setting (0.815 A on the bus would be 0.816 A, 0.1 % stiffer)
            self._prev = None
            self._last_currents = np.full(4, self.cal.failsafe_current_a)
            return CycleOutput(self._last_currents.copy(), CommandMode.PASSIVE_EQUIVALENT, estimates, valid, state,
                               faults)
        if self.law_speed is not None and not self.law_speed.update(wheel_speed_mps(signals, self.cal)):
            # a speed the law's setting was not tuned at: the damper's own setting, nothing is faulty; DEGRADED
            # too, as its fixed comfort current was measured at the thesis's speeds only
            self._prev = None
            self._last_currents = np.full(4, self.cal.failsafe_current_a)
            return CycleOutput(self._last_currents.copy(), CommandMode.PASSIVE_EQUIVALENT, estimates, valid, state,
                               faults)
        if state == EcuState.DEGRADED:
            wanted = np.full(4, self.cal.degraded_current_a)
            self._prev = None
        else:
            zs_ddot, zu_ddot = self._accelerations(signals, zu)
            self._last_inputs = ControlInputs(zs_dot=zs_dot, zu_dot=zu, zu_valid=zu_valid, zs_ddot=zs_ddot,
                                              zu_ddot=zu_ddot)
            wanted = self.controller(self._last_inputs)
        return CycleOutput(self._rate_limited(wanted), CommandMode.CURRENT, estimates, valid, state, faults)
