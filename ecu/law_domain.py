"""The speeds a control law's setting is trusted at: outside them the ECU commands the damper's own setting.

Why: a tuned setting is evidence only where it was tuned. The comfort mode's setting was tuned at 10-80
km/h (rig/comfort/tuned/); at 100 km/h on angled corrugations the same law on the true wheel velocities
made a_w 1.163 times that of the passive-equivalent damper, and with the sensor shipped then 1.445
(benchmarks/guard_sweep.py; the sensor shipped now happens to do better there, 0.931). Outside its
speeds the law is not known to be better than the fixed damper, so the ECU commands the damper's
passive-equivalent setting there (command mode ``passive_equivalent``,
the reference car exactly), stays ACTIVE (nothing is faulty) and counts the cycles.

A setting carries its speeds as two parameters every law accepts, ``speed_min_kmh`` and ``speed_max_kmh``
(a ``--controller-params`` file, or ``rig run --tuned``, which adds the tuning speeds). The edges have a
hysteresis of :data:`HYSTERESIS_KMH`, so a car cruising at an edge does not switch every cycle.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

__all__ = ["DOMAIN_KEYS", "HYSTERESIS_KMH", "LawSpeedDomain", "SpeedDomainState", "domain_of_speeds", "split_domain"]

DOMAIN_KEYS = ("speed_min_kmh", "speed_max_kmh")
"""The parameters every law accepts: the speeds its setting holds for [km/h]."""
HYSTERESIS_KMH = 1.0
"""Back inside only this far within an edge [km/h]: ten times the wheel speeds' own error (tooth
quantisation 0.065 km/h), so the noise of the speed alone never switches the law on and off."""
SMOOTHING_S = 0.5
"""The speed is the wheel speeds' mean low-passed with this time constant [s]: on a rough road at 90 km/h
the wheels' hop and slip move the raw mean by 3-4 km/h (standard deviation over 0.1 s, fatigue road), which
would switch the law at an edge many times a second."""


@dataclass(frozen=True)
class LawSpeedDomain:
    """The speeds [km/h] a law's setting holds for (either edge may be open: 0 and infinity)."""

    min_kmh: float = 0.0
    max_kmh: float = math.inf

    def __post_init__(self) -> None:
        if not (0.0 <= self.min_kmh < self.max_kmh):
            raise ValueError(f"a law's speed domain needs 0 <= speed_min_kmh < speed_max_kmh, "
                             f"got {self.min_kmh:g} and {self.max_kmh:g}")

    @property
    def bounded(self) -> bool:
        return self.min_kmh > 0.0 or math.isfinite(self.max_kmh)

    def as_params(self) -> dict[str, float]:
        """The domain as the two parameters (only the edges that are set)."""
        out = {}
        if self.min_kmh > 0.0:
            out["speed_min_kmh"] = self.min_kmh
        if math.isfinite(self.max_kmh):
            out["speed_max_kmh"] = self.max_kmh
        return out


def domain_of_speeds(speeds_kmh: Iterable[float], margin: float = 0.05,
                     margin_kmh: float = 1.08) -> LawSpeedDomain:
    """The domain of a setting tuned at ``speeds_kmh``: their range widened by ``margin`` and ``margin_kmh``.

    The margins are the out-of-domain guard's for a sensor's training speeds (5 % and 0.3 m/s,
    ecu/domain_guard.py): a setting is trusted as far beyond its evidence as a network is.
    """
    v = [float(x) for x in speeds_kmh]
    if not v:
        return LawSpeedDomain()
    return LawSpeedDomain(max(0.0, min(v) * (1 - margin) - margin_kmh), max(v) * (1 + margin) + margin_kmh)


def split_domain(params: Mapping[str, float] | None) -> tuple[dict[str, float], LawSpeedDomain]:
    """A law's parameters without the domain keys, and the domain they give (open where absent)."""
    rest = {k: float(v) for k, v in (params or {}).items() if k not in DOMAIN_KEYS}
    p = params or {}
    return rest, LawSpeedDomain(float(p.get("speed_min_kmh", 0.0)), float(p.get("speed_max_kmh", math.inf)))


class SpeedDomainState:
    """Per cycle, whether the car's speed is inside a :class:`LawSpeedDomain`, with the edges' hysteresis."""

    def __init__(self, domain: LawSpeedDomain, cycle_s: float = 0.01, hysteresis_kmh: float = HYSTERESIS_KMH,
                 smoothing_s: float = SMOOTHING_S) -> None:
        self.domain = domain
        self.hysteresis_kmh = hysteresis_kmh
        self._alpha = min(1.0, cycle_s / smoothing_s) if smoothing_s > 0 else 1.0
        self.speed_kmh: float | None = None
        """The smoothed speed the last answer was made on."""
        self.inside = True
        self.outside_cycles = 0
        """Cycles the law was held at the damper's own setting because of the speed."""

    def update(self, speed_mps: float | None) -> bool:
        """Whether the law may run this cycle (an unknown speed keeps the last answer)."""
        if speed_mps is not None and math.isfinite(speed_mps):
            raw = abs(speed_mps) * 3.6
            v = raw if self.speed_kmh is None else self.speed_kmh + self._alpha * (raw - self.speed_kmh)
            self.speed_kmh = v
            d, h = self.domain, self.hysteresis_kmh
            if self.inside:
                self.inside = d.min_kmh <= v <= d.max_kmh
            else:  # back only well inside (an edge at 0 or infinity needs no margin)
                lo = d.min_kmh + h if d.min_kmh > 0.0 else 0.0
                self.inside = lo <= v <= d.max_kmh - h
        if not self.inside:
            self.outside_cycles += 1
        return self.inside
