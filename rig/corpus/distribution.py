"""The corpus's distribution: what one scenario is, and how scenario ``i`` of seed ``S`` is drawn.

Scenario ``i`` is drawn from its own generator ``numpy.random.default_rng([S, i])``, so a corpus of
500 scenarios is the first 500 of the corpus of 1000 with the same seed, and a resumed run draws
exactly what the interrupted one would have. The distribution (version :data:`VERSION`; the
manifest records it):

* road family (probability): iso8608-B 0.10, -C 0.15, -D 0.10 (a fresh realisation), waves 0.15
  (wavelength 3-30 m, amplitude 5-30 mm, left track 0, 90 or 180 deg after the right), bump 0.10
  (50-100 mm x 2.5-4.5 m every 40-80 m), pothole 0.10 (20-60 mm deep, 0.3-1.0 m long, right, left or
  both tracks, every 15-40 m), corrugations 0.10 (10-30 mm ridges 0.2-0.5 m long every 0.8-2.5 m at
  -30..30 deg), cleats 0.05 (20-40 mm every 1.5-4 m), fatigue 0.05 (fresh seed), mixed 0.10 (fresh
  seed). Every seed is drawn and never the families' default seed, so no corpus road is a thesis road;
* speed: uniform 5-100 km/h;
* manoeuvre: straight with lane keeping 0.60, ISO 3888-1 lane change 0.15 (its speed redrawn from
  5-60 km/h: faster, its lanes ask more than the tyres give), steering sine 0.10 (5-20 deg at 0.2-1 Hz,
  the amplitude capped so that its steady-state lateral acceleration stays within 4 m/s^2), circle
  0.15 (radius at least v^2 / 5 m/s^2 and 40 m, up to 150 m);
* speed profile: constant 0.70, accelerate by 10-30 km/h 0.15, brake by 10-30 km/h 0.15;
* payload: 0 kg with probability 0.3, else uniform 0-400 kg; tyre stiffness factor uniform 0.9-1.1;
* damper policy: passive (Table 2.1, linear) 0.15; a constant current, uniform 0.3-1.6 A, 0.20;
  random piecewise-constant currents (each corner its own uniform 0.3-1.6 A, held 0.1-1 s) 0.30; a
  control law with the oracle (the ECU reads the bench truth; ``rig corpus --sensor`` puts a virtual
  sensor there instead), uniform over the registered laws but passive, 0.35.

Distribution 2 (``rig corpus --distribution 2``) widens the roads' amplitudes downwards, to ISO
8608 class A and below (the standard's smoothest class), and varies the paving: everything as
version 1 but the road family (probability): iso8608 0.35 with ``Gd(n0)`` log-uniform 4e-6 to 1.024e-3 m^3 (below class
A's mean to class D's), waves 0.15 with amplitudes log-uniform 2-30 mm, bump 0.10, pothole 0.10,
corrugations 0.10 with ridges log-uniform 5-30 mm, cleats 0.05, paving 0.10 (the fatigue family
with its geometry drawn: ISO layer ``Gd(n0)`` log-uniform 4e-6 to 4.096e-3 m^3, setts 0.08-0.30 m
long and wide, heights log-uniform within +-2 to +-15 mm, edges rounded over 5-30 mm) and mixed 0.05.
Why: on smooth roads, the wheels moving 0.02-0.05 m/s RMS (class A at 20-80 km/h), the shipped
sensor's error does not shrink with the road. Measured on 600 scenarios of each (16 epochs, the relative
loss, docs/virtual-sensor.md): with production sensor errors, version 2 has a 10-30 % lower error on
the smooth ISO roads (class A at 20 km/h 0.0142 against 0.0183 m/s). It loses 0.04 of R^2 on the
thesis and held-out sets (0.807 against 0.845, 0.795 against 0.831), where the rough roads it draws
less often are. With exact signals it gains nothing. So version 1 stays the default.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from plant.roads.iso8608 import DEFAULT_SEED
from plant.vehicle_params import VehicleParams

VERSION = 1
"""The distribution ``rig corpus`` draws unless told otherwise (:data:`VERSIONS`)."""
VERSIONS = (1, 2)
SPEED_KMH = (5.0, 100.0)
CURRENT_A = (0.3, 1.6)
MAX_LATERAL_MPS2 = 5.0
MAX_SINE_LATERAL_MPS2 = 4.0
LANE_CHANGE_MAX_KMH = 60.0
WHEELBASE_M, STEERING_RATIO = VehicleParams().wheelbase_m, VehicleParams().steering_ratio  # the sine cap's car
_ROADS = (("iso8608-B", 0.10), ("iso8608-C", 0.15), ("iso8608-D", 0.10), ("waves", 0.15), ("bump", 0.10),
          ("pothole", 0.10), ("corrugations", 0.10), ("cleats", 0.05), ("fatigue", 0.05), ("mixed", 0.10))
_ROADS_V2 = (("iso8608", 0.35), ("waves", 0.15), ("bump", 0.10), ("pothole", 0.10), ("corrugations", 0.10),
             ("cleats", 0.05), ("paving", 0.10), ("mixed", 0.05))
_STEER = (("straight", 0.60), ("lane-change", 0.15), ("sine", 0.10), ("circle", 0.15))
_PROFILE = (("constant", 0.70), ("accelerate", 0.15), ("brake", 0.15))
_POLICY = (("passive", 0.15), ("constant", 0.20), ("random", 0.30), ("law", 0.35))


@dataclass(frozen=True)
class ScenarioDraw:
    """One corpus scenario, everything needed to simulate it again."""

    index: int
    road: str
    speed_kmh: float
    duration_s: float
    steer: str
    steer_params: dict[str, float] = field(default_factory=dict)
    speed_profile: str = "constant"
    speed_change_kmh: float = 0.0
    payload_kg: float = 0.0
    tyre_stiffness_factor: float = 1.0
    policy: str = "passive"
    current_a: float = 0.0
    law: str = ""
    hold_s: tuple[float, float] = (0.1, 1.0)
    seed: int = 0
    """Seed of the policy's own draws (random currents)."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _pick(rng: np.random.Generator, table: tuple[tuple[str, float], ...]) -> str:
    names, weights = zip(*table, strict=True)
    return names[int(rng.choice(len(names), p=np.asarray(weights) / sum(weights)))]


def _seed(rng: np.random.Generator) -> int:
    while True:
        s = int(rng.integers(0, 2**31 - 1))
        if s != DEFAULT_SEED:
            return s


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(math.exp(rng.uniform(math.log(low), math.log(high))))


def _road_v2(rng: np.random.Generator) -> str:
    """A road of distribution 2: smaller amplitudes and drawn paving (the module docstring)."""
    fam = _pick(rng, _ROADS_V2)
    u, lu = rng.uniform, (lambda a, b: _log_uniform(rng, a, b))
    if fam == "iso8608":
        return f"iso8608:gd_n0_m3={lu(4e-6, 1.024e-3):.4g},seed={_seed(rng)}"
    if fam == "paving":
        return (f"fatigue:gd_n0_m3={lu(4e-6, 4.096e-3):.4g},block_length_m={u(0.08, 0.30):.3f},"
                f"block_width_m={u(0.08, 0.30):.3f},block_amplitude_m={lu(0.002, 0.015):.4f},"
                f"edge_rounding_m={u(0.005, 0.03):.4f},seed={_seed(rng)}")
    if fam == "waves":
        phase = (0, 90, 180)[int(rng.integers(3))]
        return f"waves:wavelength_m={u(3, 30):.3f},amplitude_m={lu(0.002, 0.03):.4f},phase_lr_deg={phase}"
    if fam == "corrugations":
        ridge = u(0.2, 0.5)
        return (f"corrugations:height_m={lu(0.005, 0.03):.4f},ridge_length_m={ridge:.3f},"
                f"spacing_m={u(max(0.8, ridge + 0.05), 2.5):.3f},angle_deg={u(-30, 30):.2f}")
    return _family_road(rng, fam)


def _road(rng: np.random.Generator) -> str:
    return _family_road(rng, _pick(rng, _ROADS))


def _family_road(rng: np.random.Generator, fam: str) -> str:
    """A road of family ``fam`` with version 1's parameter ranges."""
    u = rng.uniform
    if fam.startswith("iso8608") or fam in ("fatigue", "mixed"):
        return f"{fam}:seed={_seed(rng)}"
    if fam == "waves":
        phase = (0, 90, 180)[int(rng.integers(3))]
        return f"waves:wavelength_m={u(3, 30):.3f},amplitude_m={u(0.005, 0.03):.4f},phase_lr_deg={phase}"
    if fam == "bump":
        return f"bump:height_m={u(0.05, 0.10):.4f},length_m={u(2.5, 4.5):.3f},spacing_m={u(40, 80):.2f}"
    if fam == "pothole":
        side = ("right", "left", "both")[int(rng.integers(3))]
        return (f"pothole:depth_m={u(0.02, 0.06):.4f},length_m={u(0.3, 1.0):.3f},side={side},"
                f"spacing_m={u(15, 40):.2f}")
    if fam == "corrugations":
        ridge = u(0.2, 0.5)
        return (f"corrugations:height_m={u(0.01, 0.03):.4f},ridge_length_m={ridge:.3f},"
                f"spacing_m={u(max(0.8, ridge + 0.05), 2.5):.3f},angle_deg={u(-30, 30):.2f}")
    return f"cleats:height_m={u(0.02, 0.04):.4f},spacing_m={u(1.5, 4.0):.3f}"


def draw_scenario(seed: int, index: int, duration_s: float, laws: tuple[str, ...],
                  distribution: int = VERSION) -> ScenarioDraw:
    """Scenario ``index`` of the corpus of ``seed`` drawn from ``distribution`` (the module docstring)."""
    if distribution not in VERSIONS:
        raise ValueError(f"unknown corpus distribution {distribution}: use one of {', '.join(map(str, VERSIONS))}")
    rng = np.random.default_rng([seed, index])
    road = _road(rng) if distribution == 1 else _road_v2(rng)
    speed = float(round(rng.uniform(*SPEED_KMH), 2))
    steer = _pick(rng, _STEER)
    params: dict[str, float] = {}
    if steer == "lane-change":  # the ISO 3888-1 lanes ask ~0.5 g at 60 km/h: faster, the car spins
        speed = float(round(rng.uniform(SPEED_KMH[0], LANE_CHANGE_MAX_KMH), 2))
    elif steer == "sine":  # steady-state lateral acceleration of the sine's peak within 4 m/s^2
        cap = math.degrees(MAX_SINE_LATERAL_MPS2 * WHEELBASE_M * STEERING_RATIO / (speed / 3.6) ** 2)
        params = {"amplitude_deg": round(float(rng.uniform(min(5.0, cap), min(20.0, cap))), 2),
                  "frequency_hz": round(float(rng.uniform(0.2, 1.0)), 3)}
    elif steer == "circle":
        low = max(40.0, (speed / 3.6) ** 2 / MAX_LATERAL_MPS2)
        params = {"circle_radius_m": round(float(rng.uniform(low, max(low, 150.0) + 1e-9)), 2)}
    profile = _pick(rng, _PROFILE)
    change = round(float(rng.uniform(10, 30)), 2) if profile != "constant" else 0.0
    payload = 0.0 if rng.random() < 0.3 else round(float(rng.uniform(0, 400)), 1)
    tyre = round(float(rng.uniform(0.9, 1.1)), 4)
    policy = _pick(rng, _POLICY)
    current = round(float(rng.uniform(*CURRENT_A)), 4) if policy == "constant" else 0.0
    law = laws[int(rng.integers(len(laws)))] if policy == "law" else ""
    return ScenarioDraw(index=index, road=road, speed_kmh=speed, duration_s=duration_s, steer=steer,
                        steer_params=params, speed_profile=profile, speed_change_kmh=change, payload_kg=payload,
                        tyre_stiffness_factor=tyre, policy=policy, current_a=current, law=law,
                        seed=int(rng.integers(0, 2**31 - 1)))
