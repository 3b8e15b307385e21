"""The two operating modes and their road-holding and travel limits, checked per scenario.

Production CDC systems offer a comfort and a sport or balanced mode, because one number cannot
serve: on rough roads every comfort gain costs road holding. A system's result on one scenario is
compared with the passive-equivalent reference on the same scenario (the same damper at 0.815 A):

* ``comfort``: worst-corner tyre-load variation at most +25 %, tyre lift-offs at most +50 %, peak
  compression within the bump clearance (80 mm);
* ``balanced``: tyre-load variation and lift-offs no higher than the reference's, travel within
  the clearance.

A reference without lift-offs allows none (a +50 % of zero is zero): a law that makes a tyre leave
the road where the reference never does has paid in road holding.
"""

from __future__ import annotations

from dataclasses import dataclass

from plant.vehicle_params import VehicleParams

MODES = ("comfort", "balanced")


@dataclass(frozen=True)
class Limits:
    """How much worse than the reference a system may be, per scenario."""

    tyre_load_increase: float
    """Allowed relative increase of the worst corner's tyre-load variation [-]."""
    liftoff_increase: float
    """Allowed relative increase of the number of tyre lift-offs [-]."""
    peak_compression_m: float
    """Largest suspension compression allowed [m]."""


def limits(mode: str) -> Limits:
    """The limits of ``mode`` (ValueError naming the modes otherwise)."""
    clearance = VehicleParams().bump_clearance_m
    table = {"comfort": Limits(0.25, 0.50, clearance), "balanced": Limits(0.0, 0.0, clearance)}
    if mode not in table:
        raise ValueError(f"unknown mode '{mode}': use one of {', '.join(MODES)}")
    return table[mode]


def violations(row, reference, mode: str) -> list[str]:
    """What ``row`` breaks of ``mode``'s limits against ``reference`` (rows of one scenario); [] = met."""
    lim = limits(mode)
    out = []
    allowed_load = reference.tyre_load_rms_rel * (1.0 + lim.tyre_load_increase)
    if row.tyre_load_rms_rel > allowed_load + 1e-12:
        out.append(f"tyre-load variation {row.tyre_load_rms_rel:.3f} > {allowed_load:.3f}")
    allowed_lift = reference.tyre_liftoffs * (1.0 + lim.liftoff_increase)
    if row.tyre_liftoffs > allowed_lift + 1e-9:
        out.append(f"lift-offs {row.tyre_liftoffs} > {allowed_lift:g}")
    if row.peak_compression_m > lim.peak_compression_m + 1e-12:
        out.append(f"peak compression {1000 * row.peak_compression_m:.1f} mm > {1000 * lim.peak_compression_m:g} mm")
    return out
