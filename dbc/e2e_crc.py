"""AUTOSAR E2E Profile 2's CRC (CRC-8H2F), table-driven: the same numbers as cantools, 10x cheaper.

cantools' ``compute_profile2_crc`` runs crccheck's bitwise loop (8 shifts per byte in Python): about
30 us per 8-byte frame on the bench machine, and every step costs 12 of them (8 frames out of the plant,
3 out of the ECU, each checked once more by its receiver). This module keeps cantools' definition (CRC
over bytes 1..n-1 of the payload, then the data ID byte; poly 0x2F, init 0xFF, xor-out 0xFF, not
reflected: crccheck's ``Crc8Autosar``) and computes it with a 256-entry table built from crccheck's
own parameters, so the two cannot drift apart. ``tests/test_e2e_crc.py`` compares them on every data
ID and thousands of payloads.
"""

from __future__ import annotations

from crccheck.crc import Crc8Autosar

__all__ = ["check_profile2_crc", "compute_profile2_crc"]


def _table(poly: int) -> bytes:
    table = bytearray(256)
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ poly) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table[byte] = crc
    return bytes(table)


_TABLE = _table(Crc8Autosar._poly)
_INIT = Crc8Autosar._initvalue
_XOR_OUT = Crc8Autosar._xor_output


def compute_profile2_crc(payload: bytes | bytearray | memoryview, data_id: int) -> int:
    """The CRC byte of ``payload`` (its byte 0 is the CRC's place and not covered) under ``data_id``."""
    table = _TABLE
    crc = _INIT
    for i in range(1, len(payload)):
        crc = table[crc ^ payload[i]]
    return table[crc ^ (data_id & 0xFF)] ^ _XOR_OUT


def check_profile2_crc(payload: bytes | bytearray | memoryview, data_id: int) -> bool:
    """Whether byte 0 of ``payload`` is its Profile 2 CRC under ``data_id``."""
    return len(payload) >= 2 and payload[0] == compute_profile2_crc(payload, data_id)
