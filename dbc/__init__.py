"""The CAN contract shared by plant and ECU: ``suspension.dbc`` and its codec.

Both nodes import this package and nothing of each other; the DBC file is the
single source of truth for frame layout, scaling, ranges and cycle times.
"""

import common.deferred_mf4  # noqa: F401  (before python-can: see that module)

from .codec import Decoded, Receiver, Transmitter, Validity, clamp, decode, encode, quantize
from .contract import DBC_PATH, Contract, MessageSpec, SignalSpec, default_contract, load_contract
from .errors import CodecError, DbcError, DbcFileError, SignalRangeError, UnknownMessageError

__all__ = [
    "DBC_PATH",
    "CodecError",
    "Contract",
    "DbcError",
    "DbcFileError",
    "Decoded",
    "MessageSpec",
    "Receiver",
    "SignalRangeError",
    "SignalSpec",
    "Transmitter",
    "UnknownMessageError",
    "Validity",
    "clamp",
    "decode",
    "default_contract",
    "encode",
    "load_contract",
    "quantize",
]
