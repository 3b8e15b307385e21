"""``stuck-signal``: MESSAGE.SIGNAL stuck at a value, counter and CRC valid (only plausibility can tell).

The value is ``value=V`` or, by default, the signal's value in the first frame of the window; it
restarts when the window opens.
"""

from __future__ import annotations

from dataclasses import dataclass

from dbc.codec import encode
from rig.injection.registry import ProxyKind, register


@dataclass
class _Held:
    value: float | None


@register
class StuckSignal(ProxyKind):
    name = "stuck-signal"
    verb = "stuck"
    options = ("value", "p")
    help = "MESSAGE.SIGNAL stuck at value=V (default: its value at fault start), counter and CRC valid"
    example = "stuck-signal:PLANT_IMU_ACCEL.accel_z,start=3"
    target = "signal"
    decodes = True

    def new_state(self, spec) -> _Held:
        return _Held(spec.value)

    def window_opened(self, spec, state):
        return _Held(spec.value)

    def observe(self, spec, state, item, values, counter):
        if state.value is None:
            state.value = values[spec.signal]

    def apply(self, spec, state, item, rng, values, counter, contract):
        values[spec.signal] = float(state.value or 0.0)
        return [item._replace(data=encode(contract.by_frame_id(item.frame_id), values, counter, strict=False))]
