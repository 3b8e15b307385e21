"""``flood-unknown``: a third node sends random standard IDs the contract does not define.

A receiver must ignore them (and count them); the bus load grows with ``rate``.
"""

from __future__ import annotations

import random

from dbc.contract import Contract
from rig.injection.registry import NodeKind, register

_STANDARD_IDS = 0x800


def unknown_frame(rng: random.Random, contract: Contract) -> tuple[int, bytes]:
    """A random standard ID that the contract does not define, with 8 random bytes."""
    known = set(contract.frame_ids)
    while True:
        frame_id = rng.randrange(_STANDARD_IDS)
        if frame_id not in known:
            return frame_id, rng.randbytes(8)


@register
class FloodUnknown(NodeKind):
    name = "flood-unknown"
    verb = "sent"
    options = ("rate",)
    help = "a third node sends random IDs the DBC lacks, rate=HZ"
    example = "flood-unknown,rate=2000"

    def frame(self, spec, rng, counter, contract):
        frame_id, data = unknown_frame(rng, contract)
        return frame_id, data, counter
