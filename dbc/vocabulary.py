"""The bus's shared vocabulary: the corner names every per-corner signal ends in.

Signals that exist once per wheel are named ``<quantity>_<corner>`` in the DBC, the plant's channels,
datasets, features and reports alike (``current_fl``, ``wheel_speed_rr``, ``zu_dot_rl``), always in
this order: front left, front right, rear left, rear right. This is the one place that order is
written; everything that loops over corners imports it from here.
"""

from __future__ import annotations

CORNERS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
"""Front left, front right, rear left, rear right: the order of every per-corner array."""


def per_corner(quantity: str) -> tuple[str, ...]:
    """``quantity``'s four signal names in corner order, e.g. ``per_corner("current")`` -> current_fl ..."""
    return tuple(f"{quantity}_{c}" for c in CORNERS)
