"""``drop``: the frame is not forwarded (a lost frame; the receiver's timeout and counter checks see it)."""

from __future__ import annotations

from rig.injection.registry import ProxyKind, register


@register
class Drop(ProxyKind):
    name = "drop"
    verb = "dropped"
    options = ("p",)
    help = "the frame is not forwarded"
    example = "drop:PLANT_IMU_ACCEL,p=0.5,start=3,stop=6"

    def apply(self, spec, state, item, rng, values, counter, contract):
        return []
