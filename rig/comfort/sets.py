"""The evaluation's road sets: ``thesis`` (the reproduction), ``tuning`` and ``held-out`` (the headline).

Why three: a controller tuned on the roads it is scored on, or a sensor trained on them, flatters
itself. ``tuning`` is where laws and constant currents are tuned; ``held-out`` is scored and never
tuned on. They share no road realisation: every random road has its own seed (tuning 101-199,
held-out 201-299, none the families' default 8608 that the thesis roads use), the deterministic
families have other dimensions, and ``corrugations`` at an angle occur only in ``held-out``. Speeds
span 10-80 km/h. No scenario excites roll alone (anti-phase waves): the CoG's vertical acceleration
does not see roll, so its RMS is about 0 there and a percentage of it means nothing. Every
scenario is a road spec (:mod:`plant.roads.spec`) and a speed; tests/test_comfort_sets.py checks
that the sets are disjoint.
"""

from __future__ import annotations

from dataclasses import dataclass

SET_NAMES = ("thesis", "tuning", "held-out")


@dataclass(frozen=True)
class EvalScenario:
    """One road at one speed, in one set."""

    road: str
    speed_kmh: float
    scenario_set: str

    @property
    def family(self) -> str:
        return self.road.split(":")[0]


_TUNING = (
    ("iso8608-B:seed=101", 60.0), ("iso8608-C:seed=102", 30.0), ("iso8608-C:seed=103", 50.0),
    ("iso8608-D:seed=104", 20.0), ("iso8608-D:seed=105", 40.0), ("fatigue:seed=106", 20.0),
    ("waves:wavelength_m=12,amplitude_m=0.02", 50.0), ("waves:wavelength_m=20,amplitude_m=0.03,phase_lr_deg=90", 80.0),
    ("bump:height_m=0.08,length_m=3.7,spacing_m=50", 25.0), ("pothole:side=both,spacing_m=20", 40.0),
    ("cleats:height_m=0.03,spacing_m=2.5", 10.0), ("parallel:spacing_m=1.5", 25.0), ("mixed:seed=107", 50.0),
)
_HELD_OUT = (
    ("iso8608-B:seed=201", 80.0), ("iso8608-C:seed=202", 50.0), ("iso8608-C:seed=203", 70.0),
    ("iso8608-D:seed=204", 30.0), ("fatigue:seed=205", 25.0), ("waves:wavelength_m=15,amplitude_m=0.025", 60.0),
    ("waves:wavelength_m=8,amplitude_m=0.015,phase_lr_deg=90", 40.0),
    ("bump:height_m=0.1,length_m=3.7,spacing_m=60", 20.0), ("pothole:depth_m=0.04,side=right,spacing_m=30", 50.0),
    ("corrugations:angle_deg=20,spacing_m=1.6", 30.0), ("cleats:height_m=0.04,spacing_m=3", 15.0),
    ("angled:beta_max_deg=20,angle_period_m=30", 10.0), ("mixed:seed=206", 60.0),
)


def scenarios(name: str) -> tuple[EvalScenario, ...]:
    """The scenarios of set ``name`` (ValueError naming the sets otherwise)."""
    if name == "thesis":
        from plant.scenario import THESIS_ROADS, THESIS_SPEEDS_KMH  # the plant's modules only when a set is built

        return tuple(EvalScenario(r, v, name) for r in THESIS_ROADS for v in THESIS_SPEEDS_KMH)
    table = {"tuning": _TUNING, "held-out": _HELD_OUT}.get(name)
    if table is None:
        raise ValueError(f"unknown road set '{name}': use one of {', '.join(SET_NAMES)}")
    return tuple(EvalScenario(r, v, name) for r, v in table)
