"""``freeze-counter``: the alive counter stuck at its value at fault start, with a valid CRC.

A sender whose counter is stuck still computes its CRC, so only the counter check can see it.
State: the counter held, per frame ID; it restarts when the window opens.
"""

from __future__ import annotations

from dbc.codec import encode
from rig.injection.registry import ProxyKind, register


@register
class FreezeCounter(ProxyKind):
    name = "freeze-counter"
    verb = "frozen"
    options = ("p",)
    help = "the alive counter stuck at its value at fault start, with a valid CRC"
    example = "freeze-counter:PLANT_WHEEL_SPEEDS_R,start=3"
    decodes = True

    def new_state(self, spec) -> dict[int, int]:
        return {}

    def window_opened(self, spec, state):
        return {}

    def observe(self, spec, state, item, values, counter):
        state.setdefault(item.frame_id, counter)  # the first frame in the window sets it

    def apply(self, spec, state, item, rng, values, counter, contract):
        msg = contract.by_frame_id(item.frame_id)
        return [item._replace(data=encode(msg, values, state[item.frame_id], strict=False))]
