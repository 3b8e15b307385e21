"""The two writers the logger adds to python-can's: candump's exact ``-l`` lines, and a channel-safe wrapper.

See :mod:`rig.bench.logger` for why each exists.
"""

from __future__ import annotations

import copy
import gzip
from pathlib import Path
from typing import TextIO

import can

DEFAULT_DEVICE = "vcan0"


class CandumpWriter(can.Listener):
    """Writes ``candump -l`` lines: ``(%010d.%06d) DEVICE ID#DATA`` with no direction suffix.

    IDs are 3 hex digits (8 for extended), FD frames ``ID##<flags>DATA``, remote frames ``ID#R``;
    timestamps never run backwards (an earlier one repeats the last written, as python-can does).
    """

    def __init__(self, path: str | Path, device: str = DEFAULT_DEVICE) -> None:
        p = Path(path)
        self.device = device
        self.file: TextIO = (gzip.open(p, "wt", encoding="ascii") if p.suffix.lower() == ".gz"  # noqa: SIM115
                             else p.open("w", encoding="ascii"))
        self._last_us = 0

    def on_message_received(self, msg: can.Message) -> None:
        us = max(round((msg.timestamp or 0.0) * 1e6), self._last_us)
        self._last_us = us
        sec, usec = divmod(us, 1_000_000)
        if msg.is_error_frame:
            frame = f"{0x20000080:08X}#{bytes(msg.data).hex().upper()}"
        else:
            can_id = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
            if msg.is_remote_frame:
                frame = f"{can_id}#R"
            elif msg.is_fd:
                flags = (1 if msg.bitrate_switch else 0) | (2 if msg.error_state_indicator else 0)
                frame = f"{can_id}##{flags:X}{bytes(msg.data).hex().upper()}"
            else:
                frame = f"{can_id}#{bytes(msg.data).hex().upper()}"
        self.file.write(f"({sec:010d}.{usec:06d}) {self.device} {frame}\n")

    def stop(self) -> None:
        self.file.flush()
        self.file.close()


class ChannelSafeWriter(can.Listener):
    """python-can's writer for ``.blf``/``.asc``/..., fed frames whose channel it can store.

    BLF and ASC keep a small channel number that python-can takes from the trailing digits of the
    bus channel's name; a name like the rig's ``virtual`` channels that ends in a long run of digits
    (``log-...e664493``) would not fit the 16-bit field and fail the first write. Such frames are
    written without a channel (the format's default channel), everything else unchanged.
    """

    def __init__(self, writer: can.Listener) -> None:
        self.writer = writer

    def on_message_received(self, msg: can.Message) -> None:
        number = can.util.channel2int(msg.channel)
        if msg.channel is not None and (number is None or not 0 <= number < 0xFFFF):
            msg = copy.copy(msg)
            msg.channel = None
        self.writer.on_message_received(msg)

    def stop(self) -> None:
        self.writer.stop()
