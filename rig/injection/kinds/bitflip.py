"""``bitflip``: one random bit of the payload flipped (the receiver's CRC check sees BAD_CRC)."""

from __future__ import annotations

from rig.injection.registry import ProxyKind, register


@register
class Bitflip(ProxyKind):
    name = "bitflip"
    verb = "corrupted"
    options = ("p",)
    help = "one random bit of the 8 bytes flipped (the receiver sees BAD_CRC)"
    example = "bitflip:ECU_DAMPER_CMD,p=0.05"

    def applies_to(self, item):
        return bool(item.data)

    def apply(self, spec, state, item, rng, values, counter, contract):
        bit = rng.randrange(8 * len(item.data))
        data = bytearray(item.data)
        data[bit // 8] ^= 1 << (bit % 8)
        return [item._replace(data=bytes(data))]
