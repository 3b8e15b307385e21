"""The virtual sensor's input/output contract (DESIGN.md signal names).

Any ONNX model that takes these inputs, in this order, and returns the
unsprung vertical velocities of the four corners can serve as the ECU's
virtual sensor. The names are the plant's channel names, so a dataset, a
feature vector and a decoded CAN frame all speak one vocabulary.
"""

from __future__ import annotations

VIRTUAL_SENSOR_INPUTS: tuple[str, ...] = (
    "steer_wheel_angle", "steer_wheel_rate", "accel_z", "roll_angle", "roll_rate", "pitch_angle", "pitch_rate",
    "yaw_rate", "wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr",
)
"""Default input order of the virtual sensor (12 features)."""

INPUT_UNITS: dict[str, str] = {
    "steer_wheel_angle": "rad", "steer_wheel_rate": "rad/s", "accel_z": "m/s^2", "roll_angle": "rad",
    "roll_rate": "rad/s", "pitch_angle": "rad", "pitch_rate": "rad/s", "yaw_rate": "rad/s",
    "wheel_speed_fl": "rad/s", "wheel_speed_fr": "rad/s", "wheel_speed_rl": "rad/s", "wheel_speed_rr": "rad/s",
}

VIRTUAL_SENSOR_TARGETS: tuple[str, ...] = ("zu_dot_fl", "zu_dot_fr", "zu_dot_rl", "zu_dot_rr")
"""What the virtual sensor estimates: unsprung vertical velocity per corner [m/s]."""
