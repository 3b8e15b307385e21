"""The virtual sensor's input/output contract (DESIGN.md signal names).

Any ONNX model that takes these inputs, in this order, and returns the
unsprung vertical velocities of the four corners can serve as the ECU's
virtual sensor. The names are the plant's channel names, so a dataset, a
feature vector and a decoded CAN frame all speak one vocabulary.
"""

from __future__ import annotations

from collections.abc import Sequence

from dbc.contract import Contract, default_contract

VIRTUAL_SENSOR_INPUTS: tuple[str, ...] = (
    "steer_wheel_angle", "steer_wheel_rate", "accel_z", "roll_angle", "roll_rate", "pitch_angle", "pitch_rate",
    "yaw_rate", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr",
)
"""Default input order of the virtual sensor (12 features)."""

def input_units(names: Sequence[str] = VIRTUAL_SENSOR_INPUTS, contract: Contract | None = None) -> dict[str, str]:
    """The unit of each input as the DBC states it (names the DBC does not carry get '')."""
    c = contract or default_contract()
    return {n: c.unit(n) if n in c.signal_names else "" for n in names}

VIRTUAL_SENSOR_TARGETS: tuple[str, ...] = ("zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr")
"""What the virtual sensor estimates: unsprung vertical velocity per corner [m/s]."""
