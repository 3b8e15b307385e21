"""``delay``: the frame is forwarded ``delay`` seconds later; frames behind it are not held up."""

from __future__ import annotations

from rig.injection.registry import ProxyKind, register


@register
class Delay(ProxyKind):
    name = "delay"
    verb = "delayed"
    options = ("delay", "p")
    help = "forwarded delay=S seconds later (other frames are not held up)"
    example = "delay:PLANT_WHEEL_SPEEDS_F,delay=0.05"

    def check(self, spec):
        return "delay needs delay=SECONDS > 0" if spec.delay_s <= 0 else None

    def apply(self, spec, state, item, rng, values, counter, contract):
        return [item._replace(due_time=item.due_time + spec.delay_s)]
