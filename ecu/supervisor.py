"""The ECU's supervisor: which of INIT, ACTIVE, DEGRADED, FAILSAFE it is in, and why.

Each cycle the core works out the best state its inputs allow (the *candidate*):

=========  ================================================================  =============================
candidate  condition (this cycle)                                            damper command
=========  ================================================================  =============================
ACTIVE     every input valid and plausible, virtual sensor output valid      the control law
DEGRADED   IMU body signals (accel_z, roll_rate, pitch_rate) valid and       fixed comfort current
           plausible, but a virtual-sensor input or its output is not        (calibration, 0.7 A)
FAILSAFE   the body signals are missing or implausible, or no model          mode FAILSAFE: the damper's
                                                                              passive-equivalent current
=========  ================================================================  =============================

Transitions (one cycle = 10 ms at 100 Hz):

- INIT -> ACTIVE in the first cycle whose candidate is ACTIVE; INIT -> the candidate after
  ``init_timeout_cycles`` (1 s) if the inputs never all became valid. INIT commands FAILSAFE.
- Down (ACTIVE -> DEGRADED -> FAILSAFE, or ACTIVE -> FAILSAFE) at once, in the cycle the
  condition fails: a bad input is never used.
- Up (recovery) only after ``recovery_cycles`` (100 ms) consecutive cycles whose candidate is
  better than the current state; the state then becomes the worst candidate of that run. The
  debounce keeps an intermittent fault from toggling the law, and refills a temporal model's history.

DEGRADED's fixed current is the best fixed setting measured over the twelve thesis scenarios that
is not much worse than passive anywhere (0.7 A: mean RMS body acceleration -15 %, worst +3 %;
0.815 A: -9 %, worst -0.4 %; a body-only skyhook without the sensor was worse than passive).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ecu.status_flags import EcuState

_RANK = {EcuState.FAILSAFE: 0, EcuState.DEGRADED: 1, EcuState.ACTIVE: 2}


@dataclass(frozen=True)
class SupervisorConfig:
    recovery_cycles: int = 10
    """Consecutive better cycles before the state goes up."""
    init_timeout_cycles: int = 100
    """Cycles INIT waits for every input before it settles for what the inputs allow."""


@dataclass
class Transitions:
    """How often each transition happened (for the node's statistics)."""

    counts: dict[str, int] = field(default_factory=dict)

    def add(self, old: EcuState, new: EcuState) -> None:
        key = f"{old.name}->{new.name}"
        self.counts[key] = self.counts.get(key, 0) + 1


class Supervisor:
    """The state machine; :meth:`update` once per cycle with the candidate state."""

    def __init__(self, cfg: SupervisorConfig | None = None) -> None:
        self.cfg = cfg or SupervisorConfig()
        self.state = EcuState.INIT
        self.cycles_in_state = 0
        self._better_run = 0
        self._run_floor = EcuState.ACTIVE
        self.transitions = Transitions()

    def _go(self, new: EcuState) -> None:
        if new != self.state:
            self.transitions.add(self.state, new)
            self.state = new
            self.cycles_in_state = 0
        self._better_run = 0

    def update(self, candidate: EcuState) -> EcuState:
        """The state for this cycle, given the best state the inputs allow."""
        if candidate == EcuState.INIT:
            raise ValueError("the candidate state is ACTIVE, DEGRADED or FAILSAFE")
        self.cycles_in_state += 1
        if self.state == EcuState.INIT:
            if candidate == EcuState.ACTIVE or self.cycles_in_state >= self.cfg.init_timeout_cycles:
                self._go(candidate)
            return self.state
        now, cand = _RANK[self.state], _RANK[candidate]
        if cand < now:
            self._go(candidate)
        elif cand > now:
            if self._better_run == 0 or _RANK[self._run_floor] > cand:
                self._run_floor = candidate
            self._better_run += 1
            if self._better_run >= self.cfg.recovery_cycles:
                self._go(self._run_floor)
        else:
            self._better_run = 0
        return self.state

    def reset(self) -> None:
        """Back to INIT (a restart of the ECU software)."""
        self.__init__(self.cfg)
