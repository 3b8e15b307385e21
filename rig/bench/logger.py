"""The bus logger process: every frame on the bus into a file, in the format its extension names.

    python -m rig.bench.logger --interface remote --channel ws://127.0.0.1:PORT/ --out run/bus.log

``.log`` is exactly what can-utils' ``candump -l`` writes, one frame a line::

    (1700000000.123456) vcan0 123#DEADBEEF

python-can's own ``CanutilsLogWriter`` is close but appends `` R``/`` T`` (the direction that only
``candump -x`` prints) and takes the device name from ``msg.channel``, which frames from the hub do
not carry and frames from ``virtual`` fill with its channel object. :class:`CandumpWriter` therefore
writes candump's line itself with one device name for the whole file: ``--log-channel`` if given, else
the bus channel when it looks like a device name (``can0``), else ``vcan0``. ``cantools decode``,
``canplayer`` and ``can.CanutilsLogReader`` read it. Every other extension (``.asc``, ``.blf``,
``.csv``, ``.db``, ``.trc``, ``.txt``, and ``.gz`` of the text ones) uses python-can's writer via
``can.Logger``.

Hub restarts: the command line opens the ``remote`` bus with ``reconnect=True``, so a hub that stops
is reported on stderr (``bus lost: ...``), the log stays open, and logging resumes when a hub listens
on the same URL again (``bus back after ...``); frames sent while no hub ran are on no bus and so in no
log. Elsewhere (and in :func:`run_logger` by default) a lost bus ends the run with :class:`BusLostError`.

Stopping: SIGINT and SIGTERM only set a flag. The loop then drains what the bus still holds (frames
already received are never lost), and stops the writer, which flushes and closes the file (and
writes the BLF trailer), so the file is complete when the process exits with code 0.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import can
from can.io.logger import MESSAGE_WRITERS

from common.cli import OneLineArgumentParser, positive_float
from common.deferred_mf4 import enable_mf4, mf4_installed
from common.stop import StopFlag
from dbc.bus.config import BusConfig, BusConfigError, add_bus_arguments, bus_config_from_args, close_bus, open_bus
from dbc.dbc_option import add_dbc_argument, contract_from_args
from dbc.errors import DbcError
from rig.bench.log_writers import DEFAULT_DEVICE, CandumpWriter, ChannelSafeWriter

READY_PREFIX = "logger ready: "
_DEVICE_RE = re.compile(r"[A-Za-z][A-Za-z0-9_.-]{0,14}")  # a Linux interface name (IFNAMSIZ 16)
_POLL_S = 0.05
_DRAIN_QUIET_S = 0.05  # stop draining once the bus has been silent this long ...
_DRAIN_MAX_S = 1.0  # ... or after this long on a bus that never goes quiet


class CanLogError(Exception):
    """The log file cannot be written or the bus went away; the message is one line for the user."""


class BusLostError(CanLogError):
    """The bus failed while logging; the file was still closed cleanly."""


def supported_extensions() -> list[str]:
    """File extensions this machine can write (``.mf4`` only with asammdf installed)."""
    exts = [e for e in MESSAGE_WRITERS if e != ".mf4" or mf4_installed()]
    return sorted(exts)


def _format_of(path: Path) -> str:
    suffixes = [s.lower() for s in path.suffixes]
    if suffixes and suffixes[-1] == ".gz":
        return suffixes[-2] if len(suffixes) >= 2 else ".gz"
    return suffixes[-1] if suffixes else ""


def log_device_name(cfg: BusConfig, log_channel: str | None = None) -> str:
    """The device name written on every ``.log`` line (see the module docstring)."""
    if log_channel:
        return log_channel
    if cfg.channel and _DEVICE_RE.fullmatch(cfg.channel):
        return cfg.channel
    return DEFAULT_DEVICE


def check_log_path(path: str | Path) -> str:
    """The format (``.log``, ``.asc``, ...) of ``path``, or a one-line error listing the supported ones."""
    p = Path(path)
    fmt = _format_of(p)
    ok = supported_extensions()
    if fmt not in ok or (p.suffix.lower() == ".gz" and fmt in (".blf", ".db")):
        raise CanLogError(f"cannot log to {p}: unsupported extension '{''.join(p.suffixes) or '(none)'}'; "
                          f"use one of {', '.join(ok)} (text formats may add .gz)")
    return fmt


def open_writer(path: str | Path, device: str = DEFAULT_DEVICE) -> can.Listener:
    """The writer for ``path``'s extension; creates missing folders; one-line error for a bad extension."""
    p = Path(path)
    fmt = check_log_path(p)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        if fmt == ".log":
            return CandumpWriter(p, device)
        if fmt == ".mf4":
            enable_mf4()  # python-can's MF4Writer needs asammdf, deferred until here
        return ChannelSafeWriter(can.Logger(p))
    except OSError as exc:
        raise CanLogError(f"cannot write {p}: {exc.strerror or exc}; choose a writable --out") from exc


def run_logger(cfg: BusConfig, path: str | Path, *, ready: Callable[[], None] | None = None,
               stop_after_s: float | None = None, log_channel: str | None = None, reconnect: bool = False,
               on_frame: Callable[[can.Message], None] | None = None) -> int:
    """Log every frame on the bus to ``path`` until SIGINT/SIGTERM or ``stop_after_s``; return frames written.

    ``on_frame(msg)`` sees every frame after it was written (the command line counts the IDs its DBC
    does not define).

    ``ready()`` is called once the bus and the file are both open. Signal handlers are installed only
    when called from the main thread (Python allows no other), and the previous ones are restored.
    ``reconnect=True``: a lost bus is reported and reopened (see the module docstring) instead of ending
    the run with :class:`BusLostError`.
    """
    stop = threading.Event()
    previous: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            previous[s] = signal.signal(s, lambda _n, _f: stop.set())
    writer: can.Listener | None = None
    bus: can.BusABC | None = None
    count = 0
    lost: BaseException | None = None
    try:
        check_log_path(path)  # a bad extension fails before anything is opened
        bus = open_bus(cfg, reconnect=reconnect)
        writer = open_writer(path, log_device_name(cfg, log_channel))  # after the bus: no empty file on failure
        if ready is not None:
            ready()
        deadline = None if stop_after_s is None else time.monotonic() + stop_after_s
        try:
            while not stop.is_set() and (deadline is None or time.monotonic() < deadline):
                msg = bus.recv(_POLL_S)
                if msg is not None:
                    writer.on_message_received(msg)
                    count += 1
                    if on_frame is not None:
                        on_frame(msg)
            drain_end = time.monotonic() + _DRAIN_MAX_S
            while time.monotonic() < drain_end:
                msg = bus.recv(_DRAIN_QUIET_S)
                if msg is None:
                    break
                writer.on_message_received(msg)
                count += 1
                if on_frame is not None:
                    on_frame(msg)
        except Exception as exc:  # the hub closed, the adapter vanished: keep what we have
            lost = exc
    finally:
        if writer is not None:
            writer.stop()
        if bus is not None:
            close_bus(bus)
        for s, handler in previous.items():
            signal.signal(s, handler)
    if lost is not None:
        reason = " ".join(f"{type(lost).__name__}: {lost}".split())
        raise BusLostError(f"bus {cfg.describe()} lost after {count} frames ({reason}); {path} is complete up to there")
    return count


LOGGER_DESCRIPTION = ("Write every frame on the CAN bus to a file until Ctrl-C (or --duration); the extension "
                      "picks the format: .log is candump -l, .asc and .blf are Vector's, .mf4 is ASAM MDF 4 "
                      "(asammdf), .csv/.db/.trc/.txt are python-can's. The file is flushed and complete on SIGINT "
                      "and SIGTERM. With --interface remote and no --channel it joins rig bus's default hub.")


def add_logger_arguments(parser: argparse.ArgumentParser) -> None:
    """The logger's options, shared by ``rig log`` and ``python -m rig.bench.logger``."""
    add_bus_arguments(parser)
    parser.add_argument("--out", required=True, metavar="FILE",
                        help=f"log file; its extension picks the format ({', '.join(supported_extensions())})")
    parser.add_argument("--log-channel", default=None, metavar="NAME",
                        help="device name on .log lines (default: the bus channel if it is a device name, "
                             "else vcan0)")
    parser.add_argument("--duration", type=positive_float, default=None, metavar="S",
                        help="stop after S seconds (default: run until SIGINT/SIGTERM)")
    parser.add_argument("--quiet", action="store_true", help="print no ready or summary line")
    add_dbc_argument(parser)


def run_from_args(args: argparse.Namespace, prog: str) -> int:
    """Log as the parsed options say; prints ``logger ready: PATH`` once logging has begun.

    The log holds every frame as it was on the bus; the ``--dbc`` only counts the frames whose ID it
    does not define, reported in the closing line.
    """
    try:
        known = {m.frame_id for m in contract_from_args(args)}
    except DbcError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    unknown = [0]

    def _count(msg: can.Message) -> None:
        if msg.arbitration_id not in known or msg.is_extended_id:
            unknown[0] += 1

    def _ready() -> None:
        if not args.quiet:
            print(f"{READY_PREFIX}{args.out}", flush=True)

    try:
        cfg = bus_config_from_args(args)
        n = run_logger(cfg, args.out, ready=_ready, stop_after_s=args.duration, log_channel=args.log_channel,
                       reconnect=cfg.interface == "remote", on_frame=_count)
    except (BusConfigError, CanLogError) as exc:
        StopFlag.ignore_further()
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, BusLostError) else 2
    StopFlag.ignore_further()  # stopping: a second signal during interpreter shutdown must not kill us
    if not args.quiet:
        extra = f" ({unknown[0]} with an ID the DBC does not define)" if unknown[0] else ""
        print(f"logged {n} frames to {args.out}{extra}", flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m rig.bench.logger`` (``rig log`` is the same)."""
    parser = OneLineArgumentParser(prog="python -m rig.bench.logger", description=LOGGER_DESCRIPTION)
    add_logger_arguments(parser)
    return run_from_args(parser.parse_args(argv), "can_logger")


if __name__ == "__main__":
    sys.exit(main())
