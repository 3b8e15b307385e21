"""Plausibility of decoded input values and of the virtual sensor's output.

A frame can be intact (CRC, counter and DBC range all fine) and still carry nonsense: a sensor that
is stuck, a value no car reaches, a jump faster than the body can move. These checks turn such
values into missing inputs, so the supervisor degrades instead of controlling on them.

The limits are physical bounds, set well outside what the plant produces on the twelve thesis
scenarios (measured maxima on the passive car: |accel_z| 7.1 m/s^2 and 2.9 m/s^2 per 10 ms cycle,
roll/pitch rate 0.36 rad/s and 0.06 rad/s per cycle, wheel speed steps 5.2 rad/s per cycle,
unsprung velocity 1.3 m/s and 0.84 m/s per cycle), so that a fault-free run never trips them.

Stuck signals cannot be seen in one value. ``accel_z`` and ``pitch_rate`` are both excited by any
road input the car drives over (front and rear wheels meet it at different times), so one of them
bit-for-bit constant for ``stuck_cycles`` while the other moves means the constant one is stuck. On
the bus "constant" means constant to the DBC's resolution (pitch rate 1e-4 rad/s, wheel speed 0.005
rad/s), and a signal that legitimately sits on one raw value does so until the road reaches it: at a
bump's onset ``accel_z`` moves a few cycles before ``pitch_rate`` leaves zero. So the partner's motion
counts only once it is ``onset_cycles`` old and the constant signal has not followed. A wheel speed
has two partners, the other wheel of its axle and the other wheel of its side, and both must have
moved: a one-sided pothole moves the right wheels and leaves the left ones on their raw value (it
tripped the check on fault-free drives when the axle partner alone was asked), and at low speed the
rear wheel meets a bump seconds after the front one (so the side partner alone would not do either).
A wheel stuck on a rough road or while the car changes speed still has both partners moving. Roll
rate has no partner: on a road with equal left and right profiles it is legitimately constant.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import islice

import numpy as np

from dbc.vocabulary import CORNERS
from ecu.errors import ControllerError

PLAUSIBLE_RANGE: dict[str, tuple[float, float]] = {
    "accel_z": (-20.0, 20.0), "accel_x": (-15.0, 15.0), "accel_y": (-15.0, 15.0),
    "roll_rate": (-1.5, 1.5), "pitch_rate": (-1.5, 1.5), "yaw_rate": (-2.0, 2.0),
    "roll_angle": (-0.25, 0.25), "pitch_angle": (-0.25, 0.25),
    "steer_wheel_angle": (-12.0, 12.0), "steer_wheel_rate": (-20.0, 20.0),
    **{f"wheel_speed_{c}": (-5.0, 160.0) for c in CORNERS},
}
"""Physical bounds per signal (SI units); outside them a value is implausible."""

MAX_STEP_PER_CYCLE: dict[str, float] = {
    "accel_z": 15.0, "roll_rate": 0.5, "pitch_rate": 0.5, "yaw_rate": 0.3,
    "roll_angle": 0.05, "pitch_angle": 0.05, "steer_wheel_angle": 1.0, "steer_wheel_rate": 10.0,
    **{f"wheel_speed_{c}": 25.0 for c in CORNERS},
}
"""Largest plausible change between two consecutive cycles (10 ms)."""

STUCK_PARTNERS: dict[str, tuple[str, ...]] = {
    "accel_z": ("pitch_rate",), "pitch_rate": ("accel_z",),
    "wheel_speed_fl": ("wheel_speed_fr", "wheel_speed_rl"), "wheel_speed_fr": ("wheel_speed_fl", "wheel_speed_rr"),
    "wheel_speed_rl": ("wheel_speed_rr", "wheel_speed_fl"), "wheel_speed_rr": ("wheel_speed_rl", "wheel_speed_fr"),
}
"""Who must have moved (every one of them) while a signal stayed constant for it to count as stuck."""
MOVING_SPAN: dict[str, float] = {"accel_z": 0.05, "pitch_rate": 0.005, **{f"wheel_speed_{c}": 0.05
                                                                         for c in CORNERS}}
"""How far a partner must move within the window for a constant signal to count as stuck."""


@dataclass(frozen=True)
class PlausibilityConfig:
    stuck_cycles: int = 100
    """Window of the stuck-signal check (1 s at 100 Hz): long enough that the onset of a road input,
    which reaches the two partners a few cycles apart, never looks like a stuck signal."""
    onset_cycles: int = 20
    """How old a partner's motion must be before it counts against a constant signal (0.2 s at 100 Hz):
    long enough for a road input to reach both partners (measured: pitch rate leaves its raw zero 1-4
    cycles after accel_z at a bump's onset), short against the 1 s window."""
    vs_limit_mps: float = 3.0
    """Largest plausible unsprung vertical velocity."""
    vs_step_mps: float = 2.0
    """Largest plausible change of an estimate between two cycles."""
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=lambda: dict(PLAUSIBLE_RANGE))
    steps: Mapping[str, float] = field(default_factory=lambda: dict(MAX_STEP_PER_CYCLE))

    def __post_init__(self) -> None:
        if not 0 <= self.onset_cycles < self.stuck_cycles:
            raise ControllerError(f"plausibility: need 0 <= onset_cycles < stuck_cycles, got {self.onset_cycles} "
                                  f"and {self.stuck_cycles} (an allowance as long as the window finds nothing stuck)")


class SignalPlausibility:
    """Range, rate-of-change and stuck checks over the signals of successive cycles."""

    def __init__(self, names: tuple[str, ...], cfg: PlausibilityConfig | None = None) -> None:
        self.cfg = cfg or PlausibilityConfig()
        self.names = names
        self._last: dict[str, float] = {}
        self._limits = [(n, *self.cfg.ranges.get(n, (-np.inf, np.inf)), self.cfg.steps.get(n, np.inf)) for n in names]
        watched = [n for n in names if n in STUCK_PARTNERS and all(p in names for p in STUCK_PARTNERS[n])]
        self._hist = {n: deque(maxlen=self.cfg.stuck_cycles) for n in watched}
        self._run = dict.fromkeys(watched, 0)  # cycles the present value has been exactly the same
        self.stuck: set[str] = set()

    def _span(self, name: str) -> float:
        """How far ``name`` moved over the window but its newest ``onset_cycles`` values (-1 if any is missing)."""
        h = self._hist[name]
        if len(h) < h.maxlen:
            return -1.0
        stop = max(len(h) - self.cfg.onset_cycles, 1)  # islice: no copy of the window in the ECU's cycle
        if any(v is None for v in islice(h, stop)):
            return -1.0
        return max(islice(h, stop)) - min(islice(h, stop))

    def check(self, signals: Mapping[str, float | None]) -> set[str]:
        """The names among ``self.names`` whose present value is implausible this cycle."""
        bad: set[str] = set()
        for n, lo, hi, step in self._limits:
            v = signals.get(n)
            if v is None:
                self._last.pop(n, None)  # a gap: the next value starts a new reference
                continue
            last = self._last.get(n)
            if not lo <= v <= hi or (last is not None and abs(v - last) > step):
                bad.add(n)
                self._last.pop(n, None)  # one implausible cycle; the next value is judged on its own
                continue
            self._last[n] = v
        for n, h in self._hist.items():
            v = None if n in bad else signals.get(n)
            self._run[n] = 0 if v is None else (self._run[n] + 1 if h and h[-1] == v else 1)
            h.append(v)
        # a window's spans are only needed for a signal constant over the whole window (rare)
        self.stuck = {n for n, run in self._run.items() if run >= self.cfg.stuck_cycles
                      and all(self._span(p) >= MOVING_SPAN.get(p, 0.0) for p in STUCK_PARTNERS[n])}
        return bad | self.stuck


class EstimatePlausibility:
    """The virtual sensor's output: finite, within range, not jumping."""

    def __init__(self, cfg: PlausibilityConfig | None = None) -> None:
        self.cfg = cfg or PlausibilityConfig()
        self._last: list[float] | None = None  # last cycle's estimates, NaN where rejected

    def reset(self) -> None:
        self._last = None

    def check(self, zu_dot: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Per corner: True where the estimate may be used."""
        # four corners as Python floats: a third of the numpy version's cost (whose array calls dominated)
        z = np.asarray(zu_dot, dtype=np.float64).tolist()
        lim, jump = self.cfg.vs_limit_mps, self.cfg.vs_step_mps
        ok = [bool(v) and abs(x) <= lim for x, v in zip(z, np.asarray(valid, dtype=bool).tolist(), strict=True)]
        last = self._last  # NaN fails every comparison: a non-finite estimate is never ok
        if last is not None:
            ok = [o and not (math.isfinite(w) and abs(x - w) > jump) for o, x, w in zip(ok, z, last, strict=True)]
        # after a rejected cycle the next estimate is judged on its own
        self._last = [x if o else math.nan for x, o in zip(z, ok, strict=True)]
        return np.array(ok, dtype=bool)
