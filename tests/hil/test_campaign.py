"""A short fault campaign on the real bench: each fault detected as designed, no command outside the limits."""

from __future__ import annotations

import csv
from pathlib import Path

from rig.injection.campaign import DEFAULT_FAULTS, CampaignOptions, run_campaign

ONLY = ("drop-wheel-speeds-r", "bitflip-imu-rates", "spoof-command-data-id")


def test_short_campaign_detects_recovers_and_keeps_commands_in_limits(tmp_path: Path) -> None:
    opt = CampaignOptions(out=tmp_path, duration_s=6.0, start_s=3.0, stop_s=4.5, only=ONLY)
    rows = {r["fault"]: r for r in run_campaign(opt)}
    assert list(rows) == ["none", *ONLY]
    assert all(r["commands_outside_limits"] == 0 for r in rows.values()), rows

    ref = rows["none"]
    # the ECU sees no fault; the plant may count a late command now and then in real time on a loaded machine
    assert "ecu" not in ref["detected_by"].split("+") and ref["plant_failsafe_steps"] <= 12, ref
    assert ref["worst_state"] == "ACTIVE" and ref["comfort_change_pct"] == 0.0

    lost = rows["drop-wheel-speeds-r"]  # timeout after 3 cycles -> DEGRADED; back 10 cycles after the end
    # the ECU must see it; in a slow phase the plant may also count a late command in that window ("ecu+plant")
    assert lost["detected"] and "ecu" in lost["detected_by"].split("+") and lost["worst_state"] == "DEGRADED"
    assert 0.01 <= lost["time_to_detect_s"] <= 0.06 and "INPUT_TIMEOUT" in lost["fault_flags"]
    assert 0.05 <= lost["time_to_recover_s"] <= 0.3

    flipped = rows["bitflip-imu-rates"]  # every rate frame bad: body signals gone -> FAILSAFE
    assert flipped["detected"] and flipped["worst_state"] == "FAILSAFE" and "CRC" in flipped["fault_flags"]
    assert flipped["time_to_detect_s"] <= 0.03 and flipped["time_to_recover_s"] <= 0.3

    spoofed = rows["spoof-command-data-id"]  # the plant rejects them; the ECU notices someone imitates it
    assert spoofed["detected"] and "SPOOFED_FRAME" in spoofed["fault_flags"] and spoofed["worst_state"] == "ACTIVE"
    assert abs(spoofed["comfort_change_pct"]) < 10.0  # real time spreads this column by a few %

    with open(tmp_path / "campaign.csv", newline="") as fh:
        assert [r["fault"] for r in csv.DictReader(fh)] == ["none", *ONLY]
    assert (tmp_path / "campaign.md").read_text().count("\n") == 2 + 4
    stamp = (tmp_path / "runs" / "none" / "record.parquet").stat().st_mtime_ns
    again = run_campaign(CampaignOptions(out=tmp_path, duration_s=6.0, start_s=3.0, stop_s=4.5, only=ONLY,
                                         resume=True))
    assert len(again) == 4 and (tmp_path / "runs" / "none" / "record.parquet").stat().st_mtime_ns == stamp


def test_every_default_fault_has_a_unique_name_and_a_window() -> None:
    names = [f.name for f in DEFAULT_FAULTS]
    assert len(names) == len(set(names)) and names[0] == "none"
    assert all("{start}" in s and "{stop}" in s for f in DEFAULT_FAULTS for s in f.specs)
    assert [f.name for f in DEFAULT_FAULTS if not f.specs] == ["none", "none-again", "none-again-2"]
