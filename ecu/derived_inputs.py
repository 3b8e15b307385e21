"""Signals the ECU knows without any new sensor, computed each cycle for a virtual sensor that asks for them.

Why: a network fed only the 12 bus signals has to guess the damper state it runs with, although
the ECU commands every current itself; and the body's own physics gives a causal estimate of the
wheel velocity for free. A model names what it wants in its metadata ``input_names``; any name
here is computed by the ECU, every other name is read from the bus. The same functions build the
training data offline (rig/sensor/corpus_data.py), so a model sees in the ECU exactly what it
saw in training.

* ``command_current_fl`` .. ``_rr`` [A]: the currents the ECU commanded last cycle (those the
  dampers ran with while the latest frames were measured);
* ``kf_zu_dot_fl`` .. ``_rr`` [m/s]: the causal quarter-car Kalman filter (ecu/quarter_car_filter.py);
* ``kf_damped_zu_dot_fl`` .. ``_rr`` [m/s]: the same filter scheduled on the damping the ECU commanded
  (ecu/damped_quarter_car_filter.py): under a law the passive filter's damping is wrong by up to 2.5x;
* ``vehicle_speed_wheels`` [m/s]: the mean of the four wheel speeds times the calibrated rolling radius;
* ``wheel_speed_ripple_fl`` .. ``_rr`` [1]: each wheel speed over the four's mean, less 1. A wheel's speed
  carries its vertical motion: the rolling radius shrinks with the tyre's load, and a wheel climbing the
  road's slope is braked by the slope's share of its contact force (:func:`wheel_speed_ripple`);
* ``preview_zu_dot_rl``, ``_rr`` [m/s]: the sensor's own estimate of the front wheel on the same side
  one wheelbase ago (ecu/wheelbase_preview.py): fed back from the model's outputs, so it exists only
  in the loop; offline it is computed row by row (rig/sensor/evaluate.py) or, in training, from the truth.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace

import numpy as np

from dbc.vocabulary import per_corner
from ecu.calibration import EcuCalibration
from ecu.damped_quarter_car_filter import DampedQuarterCarFilter
from ecu.errors import ModelError
from ecu.quarter_car_filter import QuarterCarCalibration, QuarterCarFilter
from ecu.wheelbase_preview import PREVIEW_INPUTS, WheelbasePreview

COMMAND_INPUTS = per_corner("command_current")
KF_INPUTS = per_corner("kf_zu_dot")
KF_DAMPED_INPUTS = per_corner("kf_damped_zu_dot")
SPEED_INPUT = "vehicle_speed_wheels"
WHEEL_SPEEDS = per_corner("wheel_speed")
RIPPLE_INPUTS = per_corner("wheel_speed_ripple")
RIPPLE_MIN_RAD_S = 1.0
"""Below this mean wheel speed [rad/s] (0.36 m/s) the ripple is 0: a ratio of near-zero speeds is noise."""
DERIVED_INPUTS: dict[str, tuple[str, str]] = {
    **{n: ("A", "current the ECU commanded last cycle") for n in COMMAND_INPUTS},
    **{n: ("m/s", "causal quarter-car Kalman filter estimate") for n in KF_INPUTS},
    **{n: ("m/s", "quarter-car Kalman filter with the damping the ECU commanded") for n in KF_DAMPED_INPUTS},
    SPEED_INPUT: ("m/s", "mean wheel speed x calibrated rolling radius"),
    **{n: ("1", "that wheel's speed over the four wheels' mean, less 1") for n in RIPPLE_INPUTS},
    **{n: ("m/s", "the sensor's own front-wheel estimate of that side, one wheelbase ago") for n in PREVIEW_INPUTS},
}
"""Every derived input: name -> (unit, what it is)."""


def is_derived(name: str) -> bool:
    return name in DERIVED_INPUTS


FILTER_ACCEL_STD_KEY = "kf_accel_std_mps2"
"""The model metadata entry that sets the derived-input filters' corner-acceleration noise [m/s^2].

Why a model carries it: the filter's output is one of the network's inputs, so the network is bound to
the filter it was trained on. A model without the entry was trained on the default filter
(:class:`QuarterCarCalibration`). The guard's cross-check (ecu/domain_guard.py) reuses these estimates
when the model reads them (and its agreement limit is measured on the same filter: rig/sensor/guard_limit.py),
else it runs the default filter."""


def filter_calibration(metadata: Mapping[str, str], source: object = "the model") -> QuarterCarCalibration:
    """The quarter-car calibration of a model's derived inputs, from its ONNX metadata (``source`` names
    the file in the error of a malformed entry)."""
    qc = QuarterCarCalibration()
    raw = metadata.get(FILTER_ACCEL_STD_KEY)
    if raw is None:
        return qc
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise ModelError(f"{source}: metadata '{FILTER_ACCEL_STD_KEY}' must be a positive number of m/s^2, "
                         f"got {raw!r}")
    return replace(qc, accel_std_mps2=value)


def wheel_speed_mps(signals: Mapping[str, float | None], cal: EcuCalibration) -> float | None:
    """The car's speed [m/s] from the four wheel speeds (None if one is missing)."""
    w = [signals.get(n) for n in WHEEL_SPEEDS]
    return None if None in w else sum(w) / len(w) * cal.wheel_rolling_radius_m  # type: ignore[arg-type]


def wheel_speed_ripple(speeds_rad_s: np.ndarray) -> np.ndarray:
    """Each wheel's speed over the four's mean, less 1 (rows of FL FR RL RR [rad/s]; 0 where the mean is below
    :data:`RIPPLE_MIN_RAD_S`).

    Why a ratio: the per-mille ripple of a bump or a tyre's load change is the same share of the speed at
    10 and at 100 km/h, while the speed itself spans 30 to 1; the mean of the four takes out the car's own
    acceleration, and a wheel's part of a turn stays as a slow offset the network's window sees as such.
    """
    w = np.asarray(speeds_rad_s, dtype=np.float64)
    mean = w.mean(axis=-1, keepdims=True)
    moving = np.abs(mean) >= RIPPLE_MIN_RAD_S
    return np.where(moving, w / np.where(moving, mean, 1.0) - 1.0, 0.0)


def _ripple_now(w: list) -> list:
    """:func:`wheel_speed_ripple` of one cycle's four speeds in floats (the same sums in the same order, so the
    same numbers; a tenth of numpy's cost on four values), None for each where a speed is missing."""
    if None in w:
        return [None] * 4
    mean = (((w[0] + w[1]) + w[2]) + w[3]) / 4
    return [x / mean - 1.0 for x in w] if abs(mean) >= RIPPLE_MIN_RAD_S else [0.0] * 4


class DerivedInputs:
    """Computes the derived inputs a model asks for, one ECU cycle at a time."""

    def __init__(self, names: Iterable[str], cal: EcuCalibration | None = None,
                 qc: QuarterCarCalibration | None = None) -> None:
        """``qc``: the filters' quarter car and noise model (the model's :func:`filter_calibration`)."""
        self.cal = cal or EcuCalibration()
        self.names = tuple(n for n in names if is_derived(n))
        # the preview falls back to the filter's front estimates where the sensor has none
        needs_kf = any(n in KF_INPUTS or n in PREVIEW_INPUTS for n in self.names)
        self._kf = QuarterCarFilter(self.cal, qc) if needs_kf else None
        damped = any(n in KF_DAMPED_INPUTS for n in self.names)
        self._kf_damped = DampedQuarterCarFilter(self.cal, qc) if damped else None
        self._speed = SPEED_INPUT in self.names
        self._ripple = any(n in RIPPLE_INPUTS for n in self.names)
        self._preview = WheelbasePreview(self.cal) if any(n in PREVIEW_INPUTS for n in self.names) else None
        self._kf_front = (0.0, 0.0)

    def __bool__(self) -> bool:
        return bool(self.names)

    def reset(self) -> None:
        if self._kf is not None:
            self._kf.reset()
        if self._kf_damped is not None:
            self._kf_damped.reset()
        if self._preview is not None:
            self._preview.reset()
        self._kf_front = (0.0, 0.0)

    def update(self, signals: Mapping[str, float | None], last_currents_a: np.ndarray) -> dict[str, float | None]:
        """This cycle's derived values (None where a signal they need is missing)."""
        out: dict[str, float | None] = {}
        for i, n in enumerate(COMMAND_INPUTS):
            out[n] = float(last_currents_a[i])
        a, p, q = signals.get("accel_z"), signals.get("roll_rate"), signals.get("pitch_rate")
        imu = None if a is None or p is None or q is None else (float(a), float(p), float(q))
        if self._kf is not None:
            if imu is None:
                self._kf.reset()
                out.update(dict.fromkeys(KF_INPUTS))
            else:
                kf = self._kf.step(*imu).tolist()
                out.update(zip(KF_INPUTS, kf, strict=True))
                self._kf_front = (kf[0], kf[1])
        if self._kf_damped is not None:
            if imu is None:
                self._kf_damped.reset()
                out.update(dict.fromkeys(KF_DAMPED_INPUTS))
            else:
                out.update(zip(KF_DAMPED_INPUTS, self._kf_damped.step(*imu, last_currents_a), strict=True))
        if self._speed or self._preview is not None:
            speed = wheel_speed_mps(signals, self.cal)
            if self._speed:
                out[SPEED_INPUT] = speed
            if self._preview is not None:
                out.update(zip(PREVIEW_INPUTS, self._preview.value(speed), strict=True))
        if self._ripple:
            out.update(zip(RIPPLE_INPUTS, _ripple_now([signals.get(n) for n in WHEEL_SPEEDS]), strict=True))
        return out

    def record(self, estimate_mps: np.ndarray) -> None:
        """This cycle's estimate (FL FR RL RR), for the preview; where it has none, the filter's."""
        if self._preview is not None:
            fl, fr = float(estimate_mps[0]), float(estimate_mps[1])
            if not (math.isfinite(fl) and math.isfinite(fr)):
                fl, fr = self._kf_front
            self._preview.record(fl, fr)


def derived_columns(columns: Mapping[str, np.ndarray], cal: EcuCalibration | None = None,
                    names: Iterable[str] | None = None,
                    qc: QuarterCarCalibration | None = None) -> dict[str, np.ndarray]:
    """The derived inputs over one time-ordered run, as the ECU computes them cycle by cycle.

    ``names``: the inputs a model reads; the damping-scheduled filter runs only when they include it (or
    when ``names`` is None), since its compiled loop costs a few seconds the first time in a process.
    ``qc``: the filters' calibration, as :class:`DerivedInputs` takes it.

    The ECU's last command is the run's ``command_current_*`` (the currents applied while each row was
    measured, as a corpus run records them) where given, else the fail-safe (passive-equivalent)
    current: what the ECU commands with a passive car, and before its first command.
    """
    cal = cal or EcuCalibration()
    n = len(columns["accel_z"])
    commands_a = np.column_stack([columns.get(c, np.full(n, np.nan)) for c in COMMAND_INPUTS])
    commands_a = np.where(np.isfinite(commands_a), commands_a, cal.failsafe_current_a)
    kf = QuarterCarFilter(cal, qc).run(columns["accel_z"], columns["roll_rate"], columns["pitch_rate"])
    out = {n: np.asarray(commands_a[:, i], dtype=np.float64) for i, n in enumerate(COMMAND_INPUTS)}
    out |= {n: kf[:, i] for i, n in enumerate(KF_INPUTS)}
    if names is None or set(KF_DAMPED_INPUTS) & set(names):
        kfd = DampedQuarterCarFilter(cal, qc).run(columns["accel_z"], columns["roll_rate"], columns["pitch_rate"],
                                                  commands_a)
        out |= {n: kfd[:, i] for i, n in enumerate(KF_DAMPED_INPUTS)}
    wheels = np.column_stack([columns[n] for n in WHEEL_SPEEDS])
    out[SPEED_INPUT] = np.mean(wheels, axis=1) * cal.wheel_rolling_radius_m
    out |= {n: r for n, r in zip(RIPPLE_INPUTS, wheel_speed_ripple(wheels).T, strict=True)}
    return out
