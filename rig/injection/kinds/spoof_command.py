"""``spoof-command``: a third node sends damper-command look-alikes whose E2E protection is wrong.

Either the CRC itself is wrong (``mode=crc``) or it is a valid CRC computed with a wrong data ID
(``mode=data-id``, as a frame meant for another message would carry). The currents are plausible,
so only the E2E check can tell them from the ECU's commands.
"""

from __future__ import annotations

import random

from cantools.autosar.end_to_end import compute_profile2_crc

from dbc.codec import encode
from dbc.contract import CRC_SIGNAL, MessageSpec
from plant.damper import DamperMap
from rig.injection.registry import NodeKind, register

SPOOF_MESSAGE = "ECU_DAMPER_CMD"
SPOOF_MODES = ("crc", "data-id")
#: The semi-active damper's working range: spoofed currents look like real commands.
PLAUSIBLE_CURRENT_A = (DamperMap().current_min_a, DamperMap().current_max_a)


def spoof_payload(spec: MessageSpec, rng: random.Random, counter: int, mode: str) -> bytes:
    """A frame of ``spec`` with plausible values and a wrong E2E protection (``mode`` crc or data-id).

    Currents (unit A) lie in :data:`PLAUSIBLE_CURRENT_A`, enumerated signals take their first value
    (the damper command's ``mode`` 0, "current"), others a random in-range value. The wrong CRC always
    fails: a different CRC byte, or a different data-ID byte, which CRC-8 always detects.
    """
    values = {}
    for s in spec.signals:
        if s.unit == "A":
            values[s.name] = rng.uniform(max(s.minimum, PLAUSIBLE_CURRENT_A[0]), min(s.maximum, PLAUSIBLE_CURRENT_A[1]))
        elif s.choices:
            values[s.name] = s.physical(s.choices[0][0])
        else:
            values[s.name] = s.physical(rng.randint(s.raw_min, s.raw_max))
    valid = encode(spec, values, counter)
    raw = spec.db_message.decode(valid, scaling=False, decode_choices=False)
    if mode == "crc":
        raw[CRC_SIGNAL[0]] ^= rng.randrange(1, 256)
    else:
        wrong_id = (spec.data_id(counter) + rng.randrange(1, 256)) & 0xFF
        raw[CRC_SIGNAL[0]] = compute_profile2_crc(valid, wrong_id)
    return bytes(spec.db_message.encode(raw, scaling=False, strict=False))


@register
class SpoofCommand(NodeKind):
    name = "spoof-command"
    verb = "sent"
    options = ("rate", "mode")
    help = ("a third node sends ECU_DAMPER_CMD look-alikes with a wrong CRC (mode=crc) or a CRC of "
            "a wrong data ID (mode=data-id), rate=HZ")
    example = "spoof-command,rate=100,mode=data-id"

    def check(self, spec):
        return None if spec.mode in SPOOF_MODES else f"mode={spec.mode} is not one of {', '.join(SPOOF_MODES)}"

    def frame(self, spec, rng, counter, contract):
        msg = contract.by_name(SPOOF_MESSAGE)
        return msg.frame_id, spoof_payload(msg, rng, counter, spec.mode), (counter + 1) % msg.counter_modulus
