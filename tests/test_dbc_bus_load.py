"""Worst-case bus load of the contract (Davis et al. 2007 frame length)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dbc.bus_load import bus_load, frame_bits, frame_time_s, max_rate_hz
from dbc.contract import default_contract

C = default_contract()


def test_frame_bits() -> None:
    assert frame_bits(8) == 135  # 111 bits unstuffed + 24 worst-case stuff bits
    assert frame_bits(0) == 47 + 33 // 4
    assert frame_time_s(8, 500_000) == pytest.approx(0.27e-3)
    with pytest.raises(ValueError):
        frame_bits(9)


def test_load_at_100_hz_is_within_the_budget() -> None:
    assert bus_load(C, 500_000, 100.0) <= 0.35
    assert bus_load(C) == bus_load(C, C.bitrate, 100.0)  # the DBC's Baudrate is the default
    assert bus_load(C, rate_hz=None) == pytest.approx(bus_load(C, rate_hz=100.0))  # every cycle time is 10 ms


def test_load_equals_a_hand_computation() -> None:
    n_all, n_bench = len(C.messages), len(C.bench_only)
    assert (n_all, n_bench) == (12, 3)
    assert bus_load(C, 500_000, 100.0) == pytest.approx(n_all * 135 * 100 / 500_000)  # 32.4 %
    assert bus_load(C, 500_000, 100.0, include_bench=False) == pytest.approx((n_all - n_bench) * 135 * 100 / 500_000)
    assert bus_load(C, 1_000_000, 100.0) == pytest.approx(bus_load(C, 500_000, 100.0) / 2)


def test_load_scales_linearly_with_rate() -> None:
    base = bus_load(C, 500_000, 100.0)
    for rate in (1.0, 50.0, 200.0, 500.0, 1000.0):
        assert bus_load(C, 500_000, rate) == pytest.approx(base * rate / 100.0)
    assert max_rate_hz(C, 1.0) == pytest.approx(500_000 / (12 * 135))
    assert bus_load(C, rate_hz=max_rate_hz(C, 0.35)) == pytest.approx(0.35)


def test_module_prints_the_table() -> None:
    result = subprocess.run([sys.executable, "-m", "dbc.bus_load"], capture_output=True, text=True, timeout=60,
                            cwd=Path(__file__).resolve().parents[1])
    assert result.returncode == 0, result.stderr
    assert "32.4%" in result.stdout and "308.6 Hz" in result.stdout
