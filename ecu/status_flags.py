"""The ECU's state and fault vocabulary: the values of ECU_STATUS.state and the bits of ECU_STATUS.fault_flags.

Kept apart from the modules that set them (frame monitors, plausibility checks, supervisor) so each
of those imports one small module, and the DBC comment of ``fault_flags`` has one place to agree with.
"""

from __future__ import annotations

import enum


class EcuState(enum.IntEnum):
    """Values of ECU_STATUS.state (see the DBC and ecu/supervisor.py for the transitions)."""

    INIT = 0
    ACTIVE = 1
    DEGRADED = 2
    FAILSAFE = 3


class Fault(enum.IntFlag):
    """Bits of ECU_STATUS.fault_flags: what the ECU found wrong in this cycle."""

    INPUT_TIMEOUT = 1 << 0
    """An input message had no accepted frame for the timeout (3 cycles)."""
    CRC = 1 << 1
    COUNTER = 1 << 2
    """A counter repeated or jumped (a tolerated one-frame loss sets it too)."""
    LENGTH = 1 << 3
    RANGE = 1 << 4
    """A raw value outside its DBC range."""
    VS_INVALID = 1 << 5
    """The virtual sensor's output is NaN, out of range or changes implausibly fast."""
    MODEL_MISSING = 1 << 6
    OVERRUN = 1 << 7
    PLAUSIBILITY = 1 << 8
    """A signal outside its physical range, jumping faster than the car can, or stuck."""
    MESSAGE_INVALID = 1 << 9
    """An input message's bad-frame score reached its limit (latched until frames are good again)."""
    SPOOFED_FRAME = 1 << 10
    """A frame with one of the ECU's own IDs that the ECU did not send (another node imitates it)."""
    UNKNOWN_ID = 1 << 11
    """A frame whose ID is not in the contract."""
    SYNC_LOST = 1 << 12
    """A period ran without the plant's step-sync frame (the bench's time base): an input repeated first."""
    VS_OUT_OF_DOMAIN = 1 << 13
    """The virtual sensor runs outside its training domain (speed, inputs) or disagrees with the quarter-car
    filter (ecu/domain_guard.py): its estimate is not used."""


class CommandMode(enum.IntEnum):
    """Values of ECU_DAMPER_CMD.mode."""

    CURRENT = 0
    FAILSAFE = 1
    PASSIVE_EQUIVALENT = 2
    """The damper's own passive-equivalent setting, asked for by a working ECU (the guard's fall-back):
    exactly the reference car's damping, which no current the bus can carry (0.002 A steps) is."""


NO_FAULT = Fault(0)
