"""`rig evaluate-comfort --over-bus` gives the same table as in-process (lock-step is exact)."""

from __future__ import annotations

from dataclasses import astuple

import numpy as np

from rig.comfort.evaluate import score
from rig.comfort.over_bus import simulate_over_bus
from rig.comfort.runs import System, simulate


def test_over_bus_row_equals_in_process_row() -> None:
    system = System("proposed", "skyhook-linear", params={"alpha": 0.6, "d_min": 1100.0, "d_max": 5800.0})
    passive = simulate(System("passive", plant_passive=True), "fatigue", 20.0)
    ref_rms = score(passive, "fatigue", 20.0, "passive", None).az_rms
    local = simulate(system, "fatigue", 20.0)
    bus = simulate_over_bus(system, "fatigue", 20.0)
    assert np.max(np.abs(local["az_cog"] - bus["az_cog"])) <= 1e-9
    row_local = score(local, "fatigue", 20.0, "proposed", ref_rms)
    row_bus = score(bus, "fatigue", 20.0, "proposed", ref_rms)
    assert astuple(row_local) == astuple(row_bus)
    assert row_local.rms_change_pct != 0.0
