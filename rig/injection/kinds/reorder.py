"""``reorder``: the frame is held back and forwarded right after the next frame of its ID.

State: the frame held back, per frame ID. A held frame goes out as soon as the next frame of its ID
arrives, whether or not the window is still open, and at the latest when the stage stops (flush).
"""

from __future__ import annotations

from rig.injection.registry import Output, ProxyKind, register


@register
class Reorder(ProxyKind):
    name = "reorder"
    verb = "reordered"
    options = ("p",)
    help = "held back and forwarded right after the next frame of its ID"
    example = "reorder:PLANT_IMU_RATES,p=0.2"

    def new_state(self, spec) -> dict[int, Output]:
        return {}

    def release(self, state, item):
        held = state.pop(item.frame_id, None)
        if held is None:
            return None
        return [item, held._replace(due_time=max(item.due_time, held.due_time))]

    def apply(self, spec, state, item, rng, values, counter, contract):
        state[item.frame_id] = item
        return []

    def flush(self, state):
        out = list(state.values())
        state.clear()
        return out
