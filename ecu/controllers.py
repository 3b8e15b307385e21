"""Control laws: one signature for all, registered by name.

Every law is a pure function ``law(inputs, params, cal) -> currents`` of the
per-corner inputs of one cycle; it returns four valve currents [A], which the
ECU clamps to the damper's range before they reach the bus. Laws that need the
unsprung velocity fall back to the passive-equivalent current on a corner whose
estimate is invalid.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ecu.calibration import EcuCalibration
from ecu.errors import ControllerError


@dataclass(frozen=True)
class ControlInputs:
    """Per-corner inputs of one control cycle (FL, FR, RL, RR), SI units."""

    zs_dot: np.ndarray
    """Body vertical velocity above each wheel [m/s] (from the IMU)."""
    zu_dot: np.ndarray
    """Unsprung vertical velocity [m/s] (virtual sensor, or the bench truth in oracle mode)."""
    zu_valid: np.ndarray
    """Whether each zu_dot is usable."""


ControlLaw = Callable[[ControlInputs, Mapping[str, float], EcuCalibration], np.ndarray]
_LAWS: dict[str, tuple[ControlLaw, dict[str, float], str]] = {}


def register(name: str, defaults: Mapping[str, float], doc: str) -> Callable[[ControlLaw], ControlLaw]:
    """Add a law to the registry (``ecu run --controller NAME``)."""

    def deco(fn: ControlLaw) -> ControlLaw:
        _LAWS[name] = (fn, dict(defaults), doc)
        return fn

    return deco


def controller_names() -> tuple[str, ...]:
    return tuple(_LAWS)


def describe(name: str) -> str:
    return _LAWS[name][2]


def make_controller(name: str, params: Mapping[str, float] | None = None,
                    cal: EcuCalibration | None = None) -> Callable[[ControlInputs], np.ndarray]:
    """Bind a law to its parameters and the calibration: ``controller(inputs) -> currents``."""
    if name not in _LAWS:
        raise ControllerError(f"unknown controller '{name}'; use one of {', '.join(_LAWS)}")
    fn, defaults, _ = _LAWS[name]
    merged = dict(defaults)
    for key, value in (params or {}).items():
        if key not in defaults:
            raise ControllerError(f"controller '{name}' has no parameter '{key}'; it takes "
                                  f"{', '.join(defaults) or 'none'}")
        merged[key] = float(value)
    calib = cal or EcuCalibration()

    def controller(inputs: ControlInputs) -> np.ndarray:
        out = np.asarray(fn(inputs, merged, calib), dtype=np.float64)
        return np.clip(np.where(np.isfinite(out), out, calib.failsafe_current_a), calib.current_min_a,
                       calib.current_max_a)

    return controller


@register("passive", {}, "constant passive-equivalent current: the semi-active damper imitates Table 2.1")
def passive(inputs: ControlInputs, params: Mapping[str, float], cal: EcuCalibration) -> np.ndarray:
    return np.full(4, cal.failsafe_current_a)


@register("skyhook-2state", {}, "two-state skyhook (thesis eq. 3.4): hardest current when "
          "zs_dot (zs_dot - zu_dot) > 0, softest otherwise")
def skyhook_two_state(inputs: ControlInputs, params: Mapping[str, float], cal: EcuCalibration) -> np.ndarray:
    hard = inputs.zs_dot * (inputs.zs_dot - inputs.zu_dot) > 0.0
    out = np.where(hard, cal.current_max_a, cal.current_min_a)
    return np.where(inputs.zu_valid, out, cal.failsafe_current_a)
