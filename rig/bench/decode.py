"""Decode a bus log with the contract: every frame checked (CRC, counter, length, ID) and its signals.

Reads any python-can log format by extension (``.log`` candump, ``.asc``,
``.blf``, ``.mf4`` ...). The Parquet form is a long table (time, frame_id, message,
counter, validity, signal, value), one row per signal of each frame, which
every dataframe tool can pivot.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import can
import pyarrow as pa
import pyarrow.parquet as pq

from common.atomic_io import atomic_path
from common.deferred_mf4 import enable_mf4
from dbc.codec import Decoded, Receiver
from dbc.contract import Contract, load_contract
from rig.errors import RigError


class LogError(RigError):
    """The log file cannot be read."""


@dataclass(frozen=True)
class LogFrame:
    timestamp: float
    decoded: Decoded


def read_log(path: str | Path, contract: Contract | None = None) -> Iterator[LogFrame]:
    """Decode every frame of a log file in order (state per ID, as a receiver would)."""
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: log file not found")
    rx = Receiver(contract or load_contract())
    if path.suffix.lower() == ".mf4" and not enable_mf4():
        raise LogError(f"{path}: reading MF4 needs asammdf (pip install asammdf)")
    try:
        reader = can.LogReader(str(path))
    except ValueError as exc:
        raise LogError(f"{path}: {exc}") from None
    try:
        for msg in reader:
            if msg.is_error_frame or msg.is_remote_frame:
                continue
            yield LogFrame(msg.timestamp, rx.receive(msg.arbitration_id, bytes(msg.data),
                                                     extended=msg.is_extended_id))
    except (ValueError, IndexError) as exc:
        raise LogError(f"{path}: malformed log line ({exc})") from None
    finally:
        reader.stop()


def write_parquet(frames: Iterator[LogFrame], path: str | Path) -> int:
    cols: dict[str, list] = {k: [] for k in ("time", "frame_id", "message", "counter", "validity", "signal", "value")}
    n = 0
    for f in frames:
        d = f.decoded
        validity = "OK" if d.ok else "|".join(d.validity.reasons)
        items = d.values.items() if d.values else [("", float("nan"))]
        for sig, val in items:
            cols["time"].append(f.timestamp)
            cols["frame_id"].append(d.frame_id)
            cols["message"].append(d.name or "")
            cols["counter"].append(-1 if d.counter is None else d.counter)
            cols["validity"].append(validity)
            cols["signal"].append(sig)
            cols["value"].append(float(val))
        n += 1
    with atomic_path(path) as tmp:
        pq.write_table(pa.table(cols), tmp)
    return n


def format_value(contract: Contract, message: str, signal: str, value: float) -> str:
    """One signal as cantools prints it: the value table's name where the DBC has one, else the number
    and its unit (``state: ACTIVE``, ``current_fl: 0.815 A``)."""
    sig = contract.by_name(message).db_message.get_signal_by_name(signal)
    if sig.choices and float(value).is_integer() and int(value) in sig.choices:
        return f"{signal}: {sig.choices[int(value)]}"
    return f"{signal}: {value:.6g}{f' {sig.unit}' if sig.unit else ''}"


def format_frame(f: LogFrame, contract: Contract | None = None) -> str:
    """``(time) ID NAME signal: value unit, ...`` with INVALID and the reasons for a rejected frame."""
    d = f.decoded
    head = f"({f.timestamp:.6f}) {d.frame_id:03X} {d.name or '?'}"
    if not d.ok:
        head += " INVALID " + "|".join(d.validity.reasons)
    if d.values and d.name:
        c = contract or load_contract()
        head += " " + ", ".join(format_value(c, d.name, k, v) for k, v in d.values.items())
    return head
