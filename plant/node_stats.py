"""What the plant node counts while it runs: the counters, latencies and lateness its summary reports.

Kept apart from the node (plant/can_node.py) so the counters and how they are reported can be read,
and tested, without a bus.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from common.duration_histogram import DurationHistogram
from plant.pacer import lateness_summary

__all__ = ["NodeStats"]


@dataclass
class NodeStats:
    """What the node counts while it runs (reported at the end, and in the record)."""

    steps: int = 0
    frames_sent: int = 0
    commands_applied: int = 0
    invalid_frames: int = 0
    invalid_commands: int = 0
    commands_outside_limits: int = 0
    resends: int = 0
    saturated_values: int = 0
    failsafe_events: int = 0
    missed_cycles: int = 0
    wall_time_s: float = 0.0
    latency: DurationHistogram = field(default_factory=DurationHistogram)
    """From the step's last frame to the command answering it [s], per answered step."""
    wake_late: DurationHistogram = field(default_factory=DurationHistogram)
    """Real time: per cycle, how late the loop woke for its deadline [s] (:class:`plant.pacer.Pacer`)."""
    az_cog_sq_sum: float = 0.0
    """Running sum of the body's vertical acceleration squared [m^2/s^4]: RMS az without keeping rows."""
    answer_spin: dict[str, int | float] = field(default_factory=dict)
    """Lock-step: blocks run polling for the answer or sleeping, and their step times (plant.answer_spin)."""

    def summary(self) -> dict[str, int | float]:
        """Counters as integers, times and latencies as floats (what ``--summary-json`` writes)."""
        out: dict[str, int | float] = {k: v for k, v in self.__dict__.items()
                                       if k not in ("latency", "wake_late", "az_cog_sq_sum", "answer_spin")}
        out.update(lateness_summary(self.wake_late))
        out.update(self.answer_spin)
        if self.steps:
            out["az_cog_rms_mps2"] = float(np.sqrt(self.az_cog_sq_sum / self.steps))
        if self.latency.count:
            out.update(latency_p50_us=self.latency.percentile_us(50), latency_p99_us=self.latency.percentile_us(99))
        return out
