"""The table-driven Profile 2 CRC against cantools' reference (crccheck's bitwise CRC-8H2F)."""

from __future__ import annotations

import numpy as np
from cantools.autosar.end_to_end import check_profile2_crc as ref_check
from cantools.autosar.end_to_end import compute_profile2_crc as ref_crc

from dbc.e2e_crc import check_profile2_crc, compute_profile2_crc


def test_equals_cantools_on_every_data_id_and_random_payloads():
    rng = np.random.default_rng(7)
    for data_id in range(256):
        for payload in rng.integers(0, 256, size=(24, 8), dtype=np.uint8):
            data = bytes(payload)
            assert compute_profile2_crc(data, data_id) == ref_crc(data, data_id)


def test_equals_cantools_on_other_lengths_and_the_check_value():
    rng = np.random.default_rng(8)
    for n in (2, 3, 5, 8, 12, 16, 64):
        for payload in rng.integers(0, 256, size=(50, n), dtype=np.uint8):
            data = bytes(payload)
            assert compute_profile2_crc(data, n) == ref_crc(data, n)
    # CRC-8/AUTOSAR's check value: "123456789" -> 0xDF (here the last byte plays the data ID)
    assert compute_profile2_crc(b"\x00" + b"12345678", ord("9")) == 0xDF


def test_check_accepts_the_right_crc_and_refuses_a_flipped_bit():
    data = bytearray(b"\x00\x13\x22\x31\x40\x5f\x6e\x7d")
    data[0] = compute_profile2_crc(data, 0x42)
    assert check_profile2_crc(data, 0x42) and ref_check(bytes(data), 0x42)
    for bit in range(8, 64):
        bad = bytearray(data)
        bad[bit // 8] ^= 1 << (bit % 8)
        assert not check_profile2_crc(bad, 0x42)
        assert not ref_check(bytes(bad), 0x42)
    assert not check_profile2_crc(b"\x00", 0)
