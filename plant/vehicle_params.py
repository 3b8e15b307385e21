"""Vehicle parameters: Table 2.1 of the thesis by default, every other value sourced.

The thesis gives eight numbers (Table 2.1); a 14-degree-of-freedom model needs
more. Each additional default below is an estimate for a mid-size SUV, chosen
inside the ranges of ``shared/REFERENCES.md`` ("Typical SUV parameters beyond
Table 2.1") and documented field by field, so that nobody mistakes an estimate
for a thesis value. With these defaults the body modes fall at 1.05 Hz (front)
and 1.39 Hz (rear), wheel hop at 12.2 Hz, and the corner damping ratios are
0.34 / 0.46, as the reference expects.

Parameters load from a TOML file (``[vehicle]`` table, field names as below) and
are validated on load: a negative mass, a NaN or an unknown key is a one-line
:class:`~plant.errors.ParameterError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

from common.toml_files import read_toml_table
from plant.damper import DamperMap
from plant.errors import ParameterError

G_MPS2 = 9.80665

PAYLOAD_X_FROM_FRONT_AXLE_M = 2.90
"""Default payload position along the car: 0.24 m behind the rear axle (estimate). Rear-seat
occupants of a mid-size SUV sit 0.2-0.3 m ahead of the rear axle, the boot's load centre is
0.6-0.7 m behind it; 2.90 m is a mix of passengers and luggage, centred left to right."""
PAYLOAD_HEIGHT_M = 0.90
"""Default payload centroid height above ground (estimate): an SUV's seat cushions and boot
floor are 0.65-0.75 m up, and people and luggage have their centroids about 0.2 m above them."""


@dataclass(frozen=True)
class VehicleParams:
    """Full-vehicle parameters (SI units: kg, m, N/m, N s/m, kg m^2, rad)."""

    # --- Table 2.1 of the thesis ---
    mass_kg: float = 1963.3
    """Overall vehicle mass, sprung plus unsprung (Table 2.1)."""
    wheelbase_m: float = 2.662
    """Wheelbase (Table 2.1)."""
    cog_to_front_m: float = 1.093
    """Whole-vehicle CoG to front axle (Table 2.1)."""
    spring_front_npm: float = 25_000.0
    """Front spring rate at the wheel (Table 2.1)."""
    spring_rear_npm: float = 30_000.0
    """Rear spring rate at the wheel (Table 2.1)."""
    damping_front_nspm: float = 2500.0
    """Front passive damping at the wheel (Table 2.1): the reference system."""
    damping_rear_nspm: float = 3000.0
    """Rear passive damping at the wheel (Table 2.1): the reference system."""

    # --- estimates (REFERENCES.md, typical SUV) ---
    unsprung_front_kg: float = 50.0
    """Unsprung mass per front corner; middle of the 45-55 kg SUV range."""
    unsprung_rear_kg: float = 50.0
    """Unsprung mass per rear corner; middle of the 45-55 kg SUV range."""
    tyre_stiffness_npm: float = 270_000.0
    """Tyre vertical stiffness; middle of 250-300 kN/m, gives wheel hop near 12 Hz."""
    tyre_damping_nspm: float = 100.0
    """Tyre vertical damping; small (rubber hysteresis), a common 14-DOF choice."""
    track_front_m: float = 1.62
    """Front track; 1.60-1.65 m SUV range."""
    track_rear_m: float = 1.62
    """Rear track; 1.60-1.65 m SUV range."""
    cog_height_m: float = 0.70
    """Sprung-mass CoG height above ground; typical SUV (0.65-0.75 m)."""
    pitch_inertia_kgm2: float = 3000.0
    """Sprung-mass pitch inertia; about m_s a_s b_s (= 3000 kg m^2 here, REFERENCES)."""
    roll_inertia_kgm2: float = 800.0
    """Sprung-mass roll inertia; middle of 700-900 kg m^2."""
    yaw_inertia_kgm2: float = 3800.0
    """Whole-vehicle yaw inertia; about m (a^2 + b^2) / 2 for this mass and wheelbase."""
    wheel_radius_m: float = 0.36
    """Unloaded tyre radius; a 255/55 R18 SUV tyre."""
    wheel_inertia_kgm2: float = 1.2
    """Spin inertia of wheel, tyre, hub and brake disc."""
    steering_ratio: float = 16.0
    """Steering-wheel angle over road-wheel angle; typical SUV rack."""
    drive_split_front: float = 0.5
    """Share of drive torque on the front axle (all-wheel drive SUV)."""

    # --- tyre force model (simplified Magic Formula with relaxation) ---
    road_friction: float = 1.0
    """Peak friction coefficient of a dry road."""
    long_slip_stiffness_per_load: float = 20.0
    """Longitudinal slip stiffness over load, dFx/dkappa / Fz (passenger tyres 15-25)."""
    cornering_stiffness_per_load: float = 14.0
    """Cornering stiffness over load, dFy/dalpha / Fz [1/rad] (passenger tyres 10-18)."""
    long_shape_factor: float = 1.65
    """Magic Formula C for Fx (Pacejka's typical value)."""
    lat_shape_factor: float = 1.3
    """Magic Formula C for Fy (Pacejka's typical value)."""
    long_relaxation_m: float = 0.15
    """Longitudinal relaxation length; passenger tyres 0.1-0.3 m."""
    lat_relaxation_m: float = 0.40
    """Lateral relaxation length; passenger tyres 0.3-0.6 m."""
    rolling_resistance: float = 0.012
    """Rolling resistance coefficient on asphalt."""
    drag_area_m2: float = 1.06
    """Drag coefficient times frontal area (0.38 x 2.8 m^2)."""
    air_density_kgpm3: float = 1.2

    # --- tyre enveloping (tandem cam after Schmeitz / Pacejka ch. 10) ---
    cam_half_length_m: float = 0.36
    """Half length of each cam; circular cams of the tyre radius (ellipse a_e = b_e = r0)."""
    cam_spacing_m: float = 0.18
    """Distance between the two cams; 0.8 x the nominal contact length (0.226 m)."""

    # --- suspension travel and bump stops ---
    bump_clearance_m: float = 0.080
    """Compression travel from ride height to bump-stop contact."""
    rebound_clearance_m: float = 0.100
    """Extension travel from ride height to rebound-stop contact."""
    bump_stop_npm: float = 200_000.0
    """Linear rate of the bump and rebound stops."""
    bump_stop_cubic_npm3: float = 5.0e8
    """Cubic progression of the stops [N/m^3]: they stiffen as they compress."""

    damper: DamperMap = DamperMap()
    """Semi-active damper map (force-velocity-current) and valve lag."""

    # --- derived quantities ---
    @property
    def cog_to_rear_m(self) -> float:
        """Whole-vehicle CoG to rear axle (1.569 m for Table 2.1)."""
        return self.wheelbase_m - self.cog_to_front_m

    @property
    def unsprung_total_kg(self) -> float:
        return 2.0 * (self.unsprung_front_kg + self.unsprung_rear_kg)

    @property
    def passive_equivalent_current_a(self) -> float:
        """The semi-active damper current whose low-speed damping equals the passive front damper's."""
        return self.damper.current_for_coefficient(self.damping_front_nspm, False)

    @property
    def sprung_mass_kg(self) -> float:
        return self.mass_kg - self.unsprung_total_kg

    @property
    def sprung_cog_to_front_m(self) -> float:
        """Sprung-mass CoG to front axle: the whole CoG less the unsprung masses at the axles."""
        moment = self.mass_kg * self.cog_to_front_m - 2.0 * self.unsprung_rear_kg * self.wheelbase_m
        return moment / self.sprung_mass_kg

    @property
    def sprung_cog_to_rear_m(self) -> float:
        return self.wheelbase_m - self.sprung_cog_to_front_m

    def static_spring_loads_n(self) -> tuple[float, float, float, float]:
        """Suspension preloads FL, FR, RL, RR that hold the sprung mass in equilibrium."""
        ms_g = self.sprung_mass_kg * G_MPS2
        front = ms_g * self.sprung_cog_to_rear_m / self.wheelbase_m / 2.0
        rear = ms_g * self.sprung_cog_to_front_m / self.wheelbase_m / 2.0
        return front, front, rear, rear

    def static_tyre_loads_n(self) -> tuple[float, float, float, float]:
        """Static wheel loads FL, FR, RL, RR (they sum to m g and split b/L : a/L)."""
        s = self.static_spring_loads_n()
        uf = self.unsprung_front_kg * G_MPS2
        ur = self.unsprung_rear_kg * G_MPS2
        return s[0] + uf, s[1] + uf, s[2] + ur, s[3] + ur

    def with_payload(self, payload_kg: float, x_from_front_axle_m: float = PAYLOAD_X_FROM_FRONT_AXLE_M,
                     height_m: float = PAYLOAD_HEIGHT_M) -> VehicleParams:
        """This car carrying a point mass ``payload_kg`` on its centre line (0 = this car, unchanged).

        The payload joins the sprung mass (parallel-axis theorem; a point mass has no inertia of
        its own). With m_s, a_s, h the sprung mass, its CoG behind the front axle and its height,
        and m_p, x_p, z_p the payload's:

            m_s' = m_s + m_p,  a_s' = (m_s a_s + m_p x_p) / m_s',  h' = (m_s h + m_p z_p) / m_s'
            I_yy' = I_yy + m_s ((a_s - a_s')^2 + (h - h')^2) + m_p ((x_p - a_s')^2 + (z_p - h')^2)
            I_xx' = I_xx + m_s (h - h')^2 + m_p (z_p - h')^2
            I_zz' = I_zz + m (a - a')^2 + m_p (x_p - a')^2      (whole car about its CoG)

        stored as m' = m + m_p and a' = (m a + m_p x_p) / m' (the sprung CoG derived from them is
        a_s' above). The springs are unchanged, so the static loads grow; the states and the
        bump and rebound clearances stay measured from the (loaded) ride height, as for a car
        with a self-levelling rear axle. Without levelling, 300 kg at the default position would
        sag the rear springs 53 mm into their 80 mm bump travel: lower ``bump_clearance_m`` for that.
        """
        values = (payload_kg, x_from_front_axle_m, height_m)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values) or payload_kg < 0 \
                or height_m < 0:
            raise ParameterError(f"payload must be a finite mass >= 0 kg at a finite position above ground, got "
                                 f"{payload_kg!r} kg at x = {x_from_front_axle_m!r} m, z = {height_m!r} m")
        if payload_kg == 0:
            return self
        mp, xp, zp = float(payload_kg), float(x_from_front_axle_m), float(height_m)
        ms, a_s, h = self.sprung_mass_kg, self.sprung_cog_to_front_m, self.cog_height_m
        ms1 = ms + mp
        a_s1 = (ms * a_s + mp * xp) / ms1
        h1 = (ms * h + mp * zp) / ms1
        m, a = self.mass_kg, self.cog_to_front_m
        a1 = (m * a + mp * xp) / (m + mp)
        return self.with_changes(
            mass_kg=m + mp, cog_to_front_m=a1, cog_height_m=h1,
            pitch_inertia_kgm2=self.pitch_inertia_kgm2 + ms * ((a_s - a_s1) ** 2 + (h - h1) ** 2)
            + mp * ((xp - a_s1) ** 2 + (zp - h1) ** 2),
            roll_inertia_kgm2=self.roll_inertia_kgm2 + ms * (h - h1) ** 2 + mp * (zp - h1) ** 2,
            yaw_inertia_kgm2=self.yaw_inertia_kgm2 + m * (a - a1) ** 2 + mp * (xp - a1) ** 2)

    def with_tyre_stiffness_factor(self, factor: float) -> VehicleParams:
        """Tyre vertical stiffness scaled by ``factor`` (1 = this car): inflation pressure or tyre type.

        Roughly, +-0.5 bar of inflation changes a passenger tyre's vertical stiffness by +-15-20 %;
        only the stiffness changes (the static deflection, rolling radius and wheel hop follow).
        """
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not math.isfinite(factor) \
                or factor <= 0:
            raise ParameterError(f"tyre stiffness factor must be a positive number, got {factor!r}")
        if factor == 1:
            return self
        return self.with_changes(tyre_stiffness_npm=self.tyre_stiffness_npm * factor)

    def with_changes(self, **changes: object) -> VehicleParams:
        """A copy with some fields replaced (validated like a loaded file)."""
        p = replace(self, **changes)
        p.validate()
        return p

    def validate(self) -> None:
        """Raise ParameterError for any non-finite, non-positive or inconsistent value."""
        may_be_zero = {"tyre_damping_nspm", "damping_front_nspm", "damping_rear_nspm", "drive_split_front",
                       "rolling_resistance", "drag_area_m2", "air_density_kgpm3", "bump_stop_cubic_npm3",
                       "cog_height_m"}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, DamperMap):
                value.validate()
                continue
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ParameterError(f"vehicle parameter '{f.name}' must be a finite number, got {value!r}")
            if value < 0 or (value == 0 and f.name not in may_be_zero):
                raise ParameterError(f"vehicle parameter '{f.name}' must be positive, got {value!r}")
        if not 0 < self.cog_to_front_m < self.wheelbase_m:
            raise ParameterError(
                f"vehicle parameter 'cog_to_front_m' ({self.cog_to_front_m}) must lie inside the wheelbase "
                f"({self.wheelbase_m})"
            )
        if self.sprung_mass_kg <= 0:
            raise ParameterError("vehicle parameters: unsprung masses exceed the overall mass")
        if not 0 < self.sprung_cog_to_front_m < self.wheelbase_m:
            raise ParameterError("vehicle parameters: the sprung-mass CoG falls outside the wheelbase")
        if self.drive_split_front > 1:
            raise ParameterError(
                f"vehicle parameter 'drive_split_front' must be within 0..1, got {self.drive_split_front}")


def load_vehicle_params(path: str | Path) -> VehicleParams:
    """Read a TOML file with a ``[vehicle]`` table (and optional ``[vehicle.damper]``).

    Keys not given keep their defaults; an unknown key is an error (a typo must
    not silently fall back to a default).
    """
    path = Path(path)
    table = read_toml_table(path, "vehicle", ParameterError)
    known = {f.name for f in fields(VehicleParams)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ParameterError(f"{path}: unknown vehicle parameter(s) {', '.join(unknown)}; "
                             "'plant params' prints them all")
    values = dict(table)
    if "damper" in values:
        if not isinstance(values["damper"], dict):
            raise ParameterError(f"{path}: [vehicle.damper] must be a table")
        try:
            values["damper"] = DamperMap.from_mapping(values["damper"])
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None
    try:
        params = VehicleParams(**values)
        params.validate()
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None
    except TypeError as exc:
        raise ParameterError(f"{path}: {exc}") from None
    return params
