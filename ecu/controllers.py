"""Control laws: one signature for all, registered by name.

Every law is a pure function ``law(inputs, params) -> coefficients`` of one
cycle's per-corner inputs; it returns the desired damping coefficient of each
corner [N s/m] (NaN: "the passive-equivalent current"). The ECU turns
coefficients into valve currents with its own inverse damper map
(:mod:`ecu.damper_calibration`), clamps them to 0.3-1.6 A and, where a law needs
the unsprung velocity and its estimate is invalid, uses the passive-equivalent
current on that corner.

Sign convention as the thesis: v_rel = zs_dot - zu_dot. Front values of d_min and
d_max are given; the rear axle's are scaled by ``rear_scale`` (the passive rear/front
ratio 3000/2500 by default).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from common.toml_files import read_toml_table
from ecu.calibration import EcuCalibration
from ecu.damper_calibration import DamperCalibration, interp_scalar
from ecu.errors import ControllerError
from ecu.law_domain import DOMAIN_KEYS, split_domain


@dataclass(frozen=True)
class ControlInputs:
    """Per-corner inputs of one control cycle (FL, FR, RL, RR), SI units."""

    zs_dot: np.ndarray
    """Body vertical velocity above each wheel [m/s] (from the IMU)."""
    zu_dot: np.ndarray
    """Unsprung vertical velocity [m/s] (virtual sensor, or the bench truth in oracle mode)."""
    zu_valid: np.ndarray
    """Whether each zu_dot is usable."""
    zs_ddot: np.ndarray = field(default_factory=lambda: np.zeros(4))
    """Body vertical acceleration above each wheel [m/s^2]."""
    zu_ddot: np.ndarray = field(default_factory=lambda: np.zeros(4))
    """Unsprung vertical acceleration [m/s^2] (difference of successive zu_dot)."""


ControlLaw = Callable[[ControlInputs, Mapping[str, float]], "np.ndarray | list[float]"]
"""A law: one cycle's inputs and its parameters -> the four desired coefficients [N s/m], FL FR RL RR."""
_LAWS: dict[str, tuple[ControlLaw, dict[str, float], str]] = {}
_DAMPING = {"d_min": 1000.0, "d_max": 6000.0, "rear_scale": 1.2}


# the range of each parameter any law takes (a file is checked against these before the law sees it)
_PARAM_RANGES: dict[str, tuple[float, float, bool]] = {
    # name: (low, high, low allowed)
    "d_min": (0.0, math.inf, False),
    "d_max": (0.0, math.inf, False),
    "rear_scale": (0.0, math.inf, False),
    "crossover_hz": (0.0, math.inf, False),
    "alpha": (0.0, 1.0, True),
    "speed_min_kmh": (0.0, math.inf, True),
    "speed_max_kmh": (0.0, math.inf, False),
}


def load_controller_params(path: str | None, controller: str | None = None) -> dict[str, float]:
    """Parameters of a control law from a TOML file (a ``[controller]`` table, or top-level keys).

    Strict: a key no law takes (or, with ``controller``, that this law does not take), a value that
    is not a finite number or is out of range is a one-line :class:`ControllerError` naming the file.
    """
    if not path:
        return {}
    table = read_toml_table(path, "controller", ControllerError)
    laws = [_LAWS[controller]] if controller in _LAWS else list(_LAWS.values())
    known = {*DOMAIN_KEYS, *(k for law in laws for k in law[1])}
    unknown = sorted(set(table) - known)
    if unknown:
        takes = (f"controller '{controller}' takes {', '.join([*_LAWS[controller][1], *DOMAIN_KEYS])}"
                 if controller in _LAWS else f"known: {', '.join(sorted(known))}")
        raise ControllerError(f"{path}: unknown controller parameter(s) {', '.join(unknown)}; {takes}")
    out = {}
    for k, v in table.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ControllerError(f"{path}: controller parameter '{k}' must be a finite number, got {v!r}")
        lo, hi, lo_ok = _PARAM_RANGES.get(k, (-math.inf, math.inf, True))
        if not ((lo <= v if lo_ok else lo < v) and v <= hi):
            bound = f"within {lo:g}..{hi:g}" if math.isfinite(hi) else f"{'>=' if lo_ok else '>'} {lo:g}"
            raise ControllerError(f"{path}: controller parameter '{k}' must be {bound}, got {v!r}")
        out[k] = float(v)
    if controller in _LAWS:
        try:
            make_controller(controller, out)
        except ControllerError as exc:
            raise ControllerError(f"{path}: {exc}") from None
    return out


def write_controller_toml(path: str | Path, params: Mapping[str, float]) -> str:
    """The inverse of :func:`load_controller_params`: ``params`` as a ``[controller]`` table, written atomically.

    Why: a setting held as values (a tuned one, ``rig run --tuned``) reaches the ECU process as the same
    file a user would write, so it goes through the same strict checks there.
    """
    from common.atomic_io import atomic_path

    lines = ["[controller]"] + [f"{k} = {float(v)!r}" for k, v in params.items()]
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(lines) + "\n")
    return str(path)


def register(name: str, defaults: Mapping[str, float], doc: str) -> Callable[[ControlLaw], ControlLaw]:
    """Add a law to the registry (``ecu run --controller NAME``)."""

    def deco(fn: ControlLaw) -> ControlLaw:
        _LAWS[name] = (fn, dict(defaults), doc)
        return fn

    return deco


DEFAULT_CONTROLLER = "skyhook-linear"
"""The law ``ecu run``, ``rig run``, ``rig up`` and ``rig campaign`` use without ``--controller``: the
thesis's proposed controller, so a bare run exercises control (``passive`` is one flag away)."""


def controller_names() -> tuple[str, ...]:
    return tuple(_LAWS)


def describe(name: str) -> str:
    return _LAWS[name][2]


def defaults(name: str) -> dict[str, float]:
    return dict(_LAWS[name][1])


_AXLE_CACHE: dict[tuple[float, float], tuple[float, float, float, float]] = {}


def _axle(p: Mapping[str, float], key: str) -> tuple[float, float, float, float]:
    """``p[key]`` at the front corners, scaled by ``rear_scale`` at the rear: FL, FR, RL, RR.

    Cached by value: a law asks for the same two rows every cycle, and building them cost more than the law.
    """
    k = (p[key], p["rear_scale"])
    row = _AXLE_CACHE.get(k)
    if row is None:
        if len(_AXLE_CACHE) > 256:  # a tuning sweep passes many settings through one process
            _AXLE_CACHE.clear()
        front, rear = float(k[0]), float(k[0] * k[1])
        row = (front, front, rear, rear)
        _AXLE_CACHE[k] = row
    return row


def _switched(on: list[bool], params: Mapping[str, float]) -> list[float]:
    """d_max where ``on``, else d_min, per corner."""
    return [hi if o else lo for o, hi, lo in zip(on, _axle(params, "d_max"), _axle(params, "d_min"), strict=True)]


def make_controller(name: str, params: Mapping[str, float] | None = None, cal: EcuCalibration | None = None,
                    damper: DamperCalibration | None = None) -> Callable[[ControlInputs], np.ndarray]:
    """Bind a law to its parameters and the calibrations: ``controller(inputs) -> currents [A]``.

    The speed domain's keys (:mod:`ecu.law_domain`) are accepted and checked here, and applied by the ECU core.
    """
    if name not in _LAWS:
        raise ControllerError(f"unknown controller '{name}'; use one of {', '.join(_LAWS)}")
    fn, law_defaults, _ = _LAWS[name]
    merged = dict(law_defaults)
    try:
        own, _domain = split_domain(params)
    except ValueError as exc:
        raise ControllerError(f"controller '{name}': {exc}") from None
    for key, value in own.items():
        if key not in law_defaults:
            raise ControllerError(f"controller '{name}' has no parameter '{key}'; it takes "
                                  f"{', '.join([*law_defaults, *DOMAIN_KEYS])}")
        merged[key] = float(value)
    if "d_min" in merged and not 0 < merged["d_min"] <= merged["d_max"]:
        raise ControllerError(f"controller '{name}': need 0 < d_min <= d_max")
    calib = cal or EcuCalibration()
    dmap = damper or DamperCalibration()
    needs_zu = name != "passive"

    lo, hi = calib.current_min_a, calib.current_max_a
    fallback = min(max(calib.failsafe_current_a, lo), hi)
    tables = [(dmap.rear_nspm if rear else dmap.front_nspm, dmap.currents_a) for rear in (False, False, True, True)]
    all_valid = (True, True, True, True)

    def controller(inputs: ControlInputs) -> np.ndarray:
        coef = fn(inputs, merged)
        coef = coef.tolist() if isinstance(coef, np.ndarray) else [float(c) for c in coef]
        valid = inputs.zu_valid.tolist() if needs_zu else all_valid
        # four corners on Python floats (the damper map as np.interp computes it, then np.clip's numbers):
        # a third of the array version's cost, which was mostly call overhead on 4-element arrays
        out = [min(max(interp_scalar(c, *table), lo), hi) if ok and math.isfinite(c) else fallback
               for c, ok, table in zip(coef, valid, tables, strict=True)]
        return np.array(out)

    return controller


@register("passive", {}, "constant passive-equivalent current: the semi-active damper imitates Table 2.1")
def passive(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    return [math.nan] * 4


# The laws below work on the four corners as Python floats: the same IEEE operations, in the same order, as
# the array formulas in their docstrings (tests/test_ecu_controllers.py checks them against those), at a
# fraction of the cost of numpy calls on 4-element arrays. NaN compares false, as in the arrays: a corner
# with a NaN input gets d_min.

@register("skyhook-2state", _DAMPING, "two-state skyhook (thesis eq. 3.4): d_max when zs_dot (zs_dot - zu_dot) > 0, "
          "else d_min")
def skyhook_two_state(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``where(zs_dot (zs_dot - zu_dot) > 0, d_max, d_min)``."""
    zs, zu = inputs.zs_dot.tolist(), inputs.zu_dot.tolist()
    return _switched([s * (s - u) > 0.0 for s, u in zip(zs, zu, strict=True)], params)


# The linear skyhook's defaults are the one setting `rig tune` found best over all twelve thesis scenarios
# (alpha 0.2, d_min 1000, d_max 3000 N s/m front; grid alpha 0.2-1.0, d_min 1000-2000, d_max 3000-6000).
@register("skyhook-linear", {"d_min": 1000.0, "d_max": 3000.0, "rear_scale": 1.2, "alpha": 0.2},
          "linear skyhook (thesis eq. 3.5): saturated "
          "[alpha d_max v_rel + (1 - alpha) d_max zs_dot] / v_rel when zs_dot v_rel > 0, else d_min; alpha = 1 is "
          "the two-state law")
def skyhook_linear(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``where(zs_dot v_rel > 0, clip((a d_max v_rel + (1 - a) d_max zs_dot) / v_rel, d_min, d_max), d_min)``,
    v_rel = zs_dot - zu_dot (a |v_rel| below 1e-9 divides as 1e-9)."""
    a = params["alpha"]
    b = 1.0 - a
    out = []
    for s, u, hi, lo in zip(inputs.zs_dot.tolist(), inputs.zu_dot.tolist(), _axle(params, "d_max"),
                            _axle(params, "d_min"), strict=True):
        v = s - u
        if s * v > 0.0:
            d = (a * hi * v + b * hi * s) / (v if abs(v) > 1e-9 else 1e-9)
            out.append(min(max(d, lo), hi))  # a NaN stays NaN, as np.minimum(np.maximum(...))
        else:
            out.append(lo)
    return out


@register("add", _DAMPING, "acceleration-driven damper (thesis eq. 3.6): d_max when zs_ddot (zs_ddot - zu_ddot) "
          "> 0, else d_min")
def acceleration_driven(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``where(zs_ddot (zs_ddot - zu_ddot) > 0, d_max, d_min)``."""
    sa, ua = inputs.zs_ddot.tolist(), inputs.zu_ddot.tolist()
    return _switched([s * (s - u) > 0.0 for s, u in zip(sa, ua, strict=True)], params)


@register("groundhook", _DAMPING, "two-state groundhook: d_max when -zu_dot (zs_dot - zu_dot) > 0 (road holding)")
def groundhook(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``where(-zu_dot (zs_dot - zu_dot) > 0, d_max, d_min)``."""
    zs, zu = inputs.zs_dot.tolist(), inputs.zu_dot.tolist()
    return _switched([-u * (s - u) > 0.0 for s, u in zip(zs, zu, strict=True)], params)


@register("hybrid", {**_DAMPING, "alpha": 0.7}, "hybrid skyhook-groundhook: alpha x skyhook + (1 - alpha) x "
          "groundhook coefficient")
def hybrid(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``alpha skyhook_2state + (1 - alpha) groundhook``."""
    a = params["alpha"]
    b = 1.0 - a
    return [a * sh + b * gh for sh, gh in zip(skyhook_two_state(inputs, params), groundhook(inputs, params),
                                             strict=True)]


@register("mixed-sh-add", {**_DAMPING, "crossover_hz": 2.0}, "mixed skyhook-ADD (Savaresi & Spelta 2007): ADD "
          "switching where zs_dot^2 <= (zs_ddot / 2 pi f_c)^2, skyhook switching elsewhere")
def mixed_sh_add(inputs: ControlInputs, params: Mapping[str, float]) -> list[float]:
    """``where(zs_dot^2 - (zs_ddot / 2 pi f_c)^2 <= 0, zs_ddot v_rel > 0, zs_dot v_rel > 0)`` switches d_max/d_min."""
    alpha = 1.0 / (2.0 * math.pi * params["crossover_hz"])
    on = []
    for s, u, sa in zip(inputs.zs_dot.tolist(), inputs.zu_dot.tolist(), inputs.zs_ddot.tolist(), strict=True):
        v = s - u
        x = alpha * sa
        on.append(sa * v > 0.0 if s * s - x * x <= 0.0 else s * v > 0.0)
    return _switched(on, params)
