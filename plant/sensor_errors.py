"""Optional sensor imperfections: white noise, constant bias, quantization. Off by default.

Only sensor channels may be given errors (the truth channels are what the
evaluation measures against, so they stay exact). The noise generator is
seeded, so a run with errors is as reproducible as one without.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from plant.errors import ParameterError
from plant.layout import CH, SENSOR_CHANNELS


@dataclass(frozen=True)
class ChannelError:
    """Errors of one channel, in the channel's SI unit."""

    noise_std: float = 0.0
    bias: float = 0.0
    lsb: float = 0.0
    """Quantization step; 0 = none."""

    def __post_init__(self) -> None:
        for name in ("noise_std", "bias", "lsb"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise ParameterError(f"sensor error '{name}' must be finite, got {v!r}")
        if self.noise_std < 0 or self.lsb < 0:
            raise ParameterError("sensor noise_std and lsb must be >= 0")


@dataclass(frozen=True)
class SensorErrors:
    """Per-channel errors: ``{"accel_z": ChannelError(noise_std=0.05), ...}``."""

    channels: dict[str, ChannelError] = field(default_factory=dict)
    seed: int = 0

    def __post_init__(self) -> None:
        bad = sorted(set(self.channels) - set(SENSOR_CHANNELS))
        if bad:
            raise ParameterError(f"sensor errors given for non-sensor channel(s) {', '.join(bad)}; "
                                 f"allowed: {', '.join(SENSOR_CHANNELS)}")

    def generator(self) -> np.random.Generator:
        return np.random.default_rng(self.seed)

    def apply(self, rows: np.ndarray, rng: np.random.Generator) -> None:
        """Corrupt output rows (n, N_CHANNEL) in place."""
        for name, err in self.channels.items():
            col = CH[name]
            values = rows[:, col] + err.bias
            if err.noise_std > 0:
                values = values + rng.normal(0.0, err.noise_std, size=values.shape)
            if err.lsb > 0:
                values = np.round(values / err.lsb) * err.lsb
            rows[:, col] = values
