"""Named sensor-error profiles: the levels of production sensors, for training and testing under noise.

Why: a virtual sensor trained and scored on exact signals says nothing about a car. The profile
``production`` gives each channel the error of a production chassis sensor set; the numbers are
representative levels, stated here with their reasoning (they are not one part's datasheet):

* IMU accelerations (accel_x, accel_y, accel_z): white noise 0.010 m/s^2 at the 100 Hz output
  (a noise density of 150 ug/sqrt(Hz), typical of automotive MEMS accelerometers, over a 50 Hz
  bandwidth: 150e-6 * 9.81 * sqrt(50)); a constant bias up to +-0.02 m/s^2 (2 mg: what is left after
  the vehicle's offset compensation).
* IMU rates (roll, pitch, yaw): noise 0.0017 rad/s (0.1 deg/s: 0.014 deg/s/sqrt(Hz) over 50 Hz);
  bias up to +-0.0035 rad/s (0.2 deg/s after zero-rate compensation).
* Roll and pitch angles (the IMU's fusion estimate): noise 0.0009 rad (0.05 deg), bias up to
  +-0.0035 rad (0.2 deg).
* Steering-wheel angle: 0.1 deg steps (0.00175 rad), the resolution of a production steering-angle
  sensor; steering rate noise 0.01 rad/s.
* Wheel speeds: a 48-tooth ring read by edge timing and averaged over the 10 ms cycle: steps of
  0.05 rad/s (0.065 km/h at a 0.36 m radius) and 0.02 rad/s of jitter from the tooth-pitch error.

The biases are drawn per run from the seed (uniform within the bound), as a car's sensors carry
their own offsets; the noise is drawn per sample. Truth channels never get errors.
"""

from __future__ import annotations

import numpy as np

from plant.errors import ParameterError
from plant.sensor_errors import ChannelError, SensorErrors

_ACC = ("accel_x", "accel_y", "accel_z")
_RATE = ("roll_rate", "pitch_rate", "yaw_rate")
_ANGLE = ("roll_angle", "pitch_angle")
_WHEEL = ("wheel_speed_fl", "wheel_speed_fr", "wheel_speed_rl", "wheel_speed_rr")

PRODUCTION: dict[str, tuple[float, float, float]] = {
    **dict.fromkeys(_ACC, (0.010, 0.02, 0.0)),
    **dict.fromkeys(_RATE, (0.0017, 0.0035, 0.0)),
    **dict.fromkeys(_ANGLE, (0.0009, 0.0035, 0.0)),
    "steer_wheel_angle": (0.0, 0.0, 0.00175),
    "steer_wheel_rate": (0.01, 0.0, 0.0),
    **dict.fromkeys(_WHEEL, (0.02, 0.0, 0.05)),
}
"""channel -> (noise std, bias bound, quantisation step), SI units of the channel."""

PROFILES = {"production": PRODUCTION}
EXACT = "exact"
"""The name commands give to no profile: every sensor channel exact."""


def sensor_profile(name: str, seed: int) -> SensorErrors:
    """The errors of profile ``name`` for one run: biases drawn from ``seed``, noise seeded by it."""
    table = PROFILES.get(name)
    if table is None:
        raise ParameterError(f"unknown sensor-error profile '{name}': use one of {', '.join(PROFILES)}")
    rng = np.random.default_rng([seed, 17])
    channels = {ch: ChannelError(noise_std=n, bias=float(rng.uniform(-b, b)) if b else 0.0, lsb=q)
                for ch, (n, b, q) in table.items()}
    return SensorErrors(channels, seed=seed)


def apply_to_columns(columns: dict[str, np.ndarray], errors: SensorErrors) -> dict[str, np.ndarray]:
    """A copy of ``columns`` with the errors applied to the sensor channels it has (truth untouched)."""
    rng = errors.generator()
    out = dict(columns)
    for name, err in errors.channels.items():
        if name not in out:
            continue
        values = np.asarray(out[name], dtype=np.float64) + err.bias
        if err.noise_std > 0:
            values = values + rng.normal(0.0, err.noise_std, size=values.shape)
        if err.lsb > 0:
            values = np.round(values / err.lsb) * err.lsb
        out[name] = values
    return out
