"""``duplicate``: the frame is forwarded twice (the receiver's counter check sees a repeat)."""

from __future__ import annotations

from rig.injection.registry import ProxyKind, register


@register
class Duplicate(ProxyKind):
    name = "duplicate"
    verb = "duplicated"
    options = ("p",)
    help = "forwarded twice"
    example = "duplicate:ECU_DAMPER_CMD,p=0.1"

    def apply(self, spec, state, item, rng, values, counter, contract):
        return [item, item]
