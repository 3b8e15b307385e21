"""The out-of-domain guard: the virtual sensor is trusted only where it was trained, and while physics agrees.

Why: a network outside its training data returns finite, in-range, smooth numbers that are wrong
(the thesis network at 60 km/h, trained up to 25 km/h, made comfort 91 % worse than passive, and
no plausibility check noticed). Each cycle the guard checks

1. **speed**: the car's speed from the wheel speeds within the training speeds (widened by
   ``speed_margin``), from the model's metadata ``training_domain.speed_mps``, or else the range of
   its ``training_scenarios`` speeds;
2. **damper policy**: the ECU's law (``passive`` for the passive law, ``law`` for any other) among the damper
   policies of the model's training data (``training_domain.policies`` or ``training_policies``; a model that
   names none skips this check): a network trained on the passive car never saw the dampers a law makes (the
   thesis network's in-loop R^2 under skyhook was 0.24 on its own roads), so it does not drive one;
3. **inputs**: every bus input within its training 0.1-99.9 % quantiles widened by
   ``quantile_margin`` of their width (``training_domain.input_quantiles``; a model without them
   skips this check), debounced over ``debounce_cycles``;
4. **agreement**: the RMS over the last ``window_cycles`` of the difference between the network's
   estimate and the ECU's quarter-car Kalman filter stays below
   ``abs_limit_mps + rel_limit * RMS(filter)``: the filter knows no road, so it cannot be fooled by one
   (``abs_limit_mps`` the model's own from its metadata where it has one, rig/sensor/guard_limit.py).

Any of them failing sets Fault.VS_OUT_OF_DOMAIN and the estimate counts as invalid, so the
supervisor moves to DEGRADED; it comes back with the supervisor's usual hysteresis.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ecu.calibration import EcuCalibration
from ecu.derived_inputs import KF_INPUTS, SPEED_INPUT, is_derived, wheel_speed_mps
from ecu.quarter_car_filter import QuarterCarFilter


@dataclass(frozen=True)
class GuardConfig:
    speed_margin: float = 0.05
    speed_margin_mps: float = 0.3
    """Allowed speed: [min (1 - margin) - margin_mps, max (1 + margin) + margin_mps] of the training speeds.
    Narrow, because a network is not trusted beyond the speeds it saw: with 20 % and 1 m/s the thesis
    networks (trained at 10-25 km/h) ran their law at 5 and 30 km/h, worse than passive-equivalent in 35-38
    of 68 cases of benchmarks/guard_sweep.py (cleats at 5 km/h +2.7 %). The 0.3 m/s (1.1 km/h) is far
    more than the wheel speeds' own error (tooth quantisation 0.065 km/h, jitter 0.02 rad/s)."""
    quantile_margin: float = 0.5
    """An input may exceed its training 0.1-99.9 % range by this fraction of the range's width."""
    debounce_cycles: int = 5
    """Consecutive out-of-range cycles before the inputs count as out of domain (one noisy sample is not)."""
    window_cycles: int = 50
    """The agreement check's window (0.5 s at 100 Hz)."""
    abs_limit_mps: float = 0.3
    rel_limit: float = 3.0
    """The default, for a model that carries no limit of its own (``training_domain.agreement_abs_limit_mps``,
    measured on its validation scenarios by rig/sensor/guard_limit.py). Set so that the thesis network on
    its own roads and speeds (where it is accurate and the filter is the one that errs) never trips it:
    measured over the thesis set, 0 of 36 000 cycles. A sensor better than the filter needs more room:
    under a soft law the wheels move far more than the passive-damped filter believes."""


@dataclass(frozen=True)
class TrainingDomain:
    """What a model saw in training (from its ONNX metadata)."""

    speed_mps: tuple[float, float] | None
    quantiles: dict[str, tuple[float, float]]
    agreement_abs_limit_mps: float | None = None
    """The model's own agreement limit (None: GuardConfig's)."""
    policies: frozenset[str] | None = None
    """The damper policies of its training data (passive, constant, random, law); None: the model does not say."""

    @classmethod
    def from_metadata(cls, meta: Mapping[str, str]) -> TrainingDomain:
        dom = json.loads(meta["training_domain"]) if "training_domain" in meta else {}
        speed = tuple(dom["speed_mps"]) if dom.get("speed_mps") else None
        if speed is None and "training_scenarios" in meta:
            v = [float(s["speed_kmh"]) / 3.6 for s in json.loads(meta["training_scenarios"])]
            speed = (min(v), max(v)) if v else None
        q = {k: (float(a), float(b)) for k, (a, b) in dom.get("input_quantiles", {}).items()}
        limit = dom.get("agreement_abs_limit_mps")
        pol = dom.get("policies") or (json.loads(meta["training_policies"]) if "training_policies" in meta else None)
        return cls(speed, q, float(limit) if limit is not None else None,  # type: ignore[arg-type]
                   frozenset(pol) if pol else None)


def law_policy(controller: str) -> str:
    """The damper policy an ECU law makes, in the corpus's words: ``passive`` for the passive law, else ``law``."""
    return "passive" if controller == "passive" else "law"


def policy_warning(meta: Mapping[str, str], controller: str) -> str | None:
    """The one-line warning for a run whose law the model's training data never saw (None: it saw it).

    Why: the ECU then stays DEGRADED at the passive-equivalent setting for the whole run, which looks like a
    fault to whoever started the run to watch the law work.
    """
    seen = TrainingDomain.from_metadata(meta).policies
    if seen is None or law_policy(controller) in seen:
        return None
    return (f"the virtual sensor was trained under damper policy {', '.join(sorted(seen))} only, so with controller "
            f"'{controller}' the out-of-domain guard holds the dampers at the passive-equivalent setting the whole "
            "run; --no-guard runs the law on it, as the thesis did")


class DomainGuard:
    """Per-cycle domain and agreement checks for one loaded virtual sensor."""

    def __init__(self, domain: TrainingDomain, input_names: tuple[str, ...], cfg: GuardConfig | None = None,
                 cal: EcuCalibration | None = None, policy: str | None = None) -> None:
        self.cfg = cfg or GuardConfig()
        self.cal = cal or EcuCalibration()
        self.domain = domain
        self.policy_reason = ""
        """Why the ECU's damper policy (``policy``: :func:`law_policy`) is outside the training data's, or empty."""
        if policy is not None and domain.policies is not None and policy not in domain.policies:
            self.policy_reason = (f"damper policy '{policy}' not in the model's training data "
                                  f"({', '.join(sorted(domain.policies))})")
        c = self.cfg
        if domain.speed_mps is not None:
            lo, hi = domain.speed_mps
            self._speed = (lo * (1 - c.speed_margin) - c.speed_margin_mps,
                           hi * (1 + c.speed_margin) + c.speed_margin_mps)
        else:
            self._speed = (-np.inf, np.inf)
        names = [n for n in input_names if n in domain.quantiles and not is_derived(n)]
        self._names = tuple(names)
        bounds = []
        for n in names:
            lo, hi = domain.quantiles[n]
            bounds.append((n, lo - c.quantile_margin * (hi - lo), hi + c.quantile_margin * (hi - lo)))
        self._bounds = tuple(bounds)
        self._kf = QuarterCarFilter(self.cal)
        self.abs_limit_mps = (domain.agreement_abs_limit_mps if domain.agreement_abs_limit_mps is not None
                              else c.abs_limit_mps)
        self.reset()

    def reset(self) -> None:
        # Plain floats, not numpy: four corners and a few comparisons a cycle cost less as Python than as
        # array calls (the check runs every 10 ms cycle beside the network).
        self._kf.reset()
        n = self.cfg.window_cycles
        self._diff = [(0.0, 0.0, 0.0, 0.0)] * n
        self._ref = [(0.0, 0.0, 0.0, 0.0)] * n
        self._d2 = [0.0] * 4
        self._r2 = [0.0] * 4
        self._lap_d2 = [0.0] * 4  # this lap of the window so far (indices 0..k % n), summed in order
        self._lap_r2 = [0.0] * 4
        self._k = 0
        self._filled = 0
        self._out_run = 0
        self.reason = ""

    def check(self, signals: Mapping[str, float | None], estimate: np.ndarray) -> bool:
        """True if the estimate may be used this cycle; ``reason`` says why not."""
        a, p, q = signals.get("accel_z"), signals.get("roll_rate"), signals.get("pitch_rate")
        if a is None or p is None or q is None:
            self.reset()
            return True  # the IMU's own checks handle a lost IMU (FAILSAFE)
        kf = [signals.get(n) for n in KF_INPUTS]  # a model that reads the ECU's filter: reuse it, not a twin
        ref = tuple(float(v) for v in kf) if None not in kf else tuple(
            self._kf.step(float(a), float(p), float(q)).tolist())
        self.reason = self.policy_reason
        v = signals.get(SPEED_INPUT) if SPEED_INPUT in signals else wheel_speed_mps(signals, self.cal)  # the ECU's own
        if v is not None and not self._speed[0] <= v <= self._speed[1]:
            self.reason = f"speed {v:.1f} m/s outside {self._speed[0]:.1f}..{self._speed[1]:.1f}"
        if self._bounds:
            outside = next((n for n, lo, hi in self._bounds
                            if (x := signals.get(n)) is None or not lo <= x <= hi), None)
            self._out_run = self._out_run + 1 if outside is not None else 0
            if self._out_run >= self.cfg.debounce_cycles and not self.reason:
                self.reason = f"input {outside} outside its training range"
        est = estimate.tolist()
        if all(map(math.isfinite, est)):
            n = self.cfg.window_cycles
            i = self._k % n
            diff = tuple(e - r for e, r in zip(est, ref, strict=True))
            # running sums of squares over the window: O(1) per cycle. Their rounding drift is cut once per
            # window by the window's own sums, accumulated a term a cycle in window order (so no cycle pays
            # for a whole window's sum: that had been the guard's p99)
            old_d, old_r = self._diff[i], self._ref[i]
            d2, r2, lap_d2, lap_r2 = self._d2, self._r2, self._lap_d2, self._lap_r2
            for c in range(4):
                dd, rr = diff[c] * diff[c], ref[c] * ref[c]
                d2[c] += dd - old_d[c] * old_d[c]
                r2[c] += rr - old_r[c] * old_r[c]
                lap_d2[c] += dd
                lap_r2[c] += rr
            self._diff[i], self._ref[i] = diff, ref
            self._k += 1
            if i == n - 1:  # the lap's sums are now exactly the window's
                self._d2, self._r2 = lap_d2, lap_r2
                self._lap_d2, self._lap_r2 = [0.0] * 4, [0.0] * 4
            self._filled = min(self._filled + 1, n)
            if self._filled == n and not self.reason:
                lim = self.abs_limit_mps
                for c in range(4):  # the RMS of each corner over the window against its limit
                    d = math.sqrt(max(self._d2[c], 0.0) / n)
                    if d > lim + self.cfg.rel_limit * math.sqrt(max(self._r2[c], 0.0) / n):
                        self.reason = f"estimate disagrees with the quarter-car filter (corner {c}: RMS {d:.2f} m/s)"
                        break
        return not self.reason
