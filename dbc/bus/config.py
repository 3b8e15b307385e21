"""How every node gets its python-can bus: command-line flags -> :class:`BusConfig` -> :func:`open_bus`.

The plant, the ECU and the rig's logger all take the same three flags, so one bus description works
for every process of a run:

    --interface remote --channel ws://127.0.0.1:54701/     the rig's hub (default between processes)
    --interface socketcan --channel vcan0                  Linux SocketCAN (needs the vcan kernel module)
    --interface udp_multicast                              serverless; a sender receives its own frames
    --interface virtual                                    one process only (tests)
    --bus-arg bitrate=500000 --bus-arg fd=false            interface keyword arguments, typed

With ``--interface`` given, exactly these flags are used and python-can's configuration files and
environment are ignored, so a run is reproducible whatever the user's ``~/.canrc`` says. Without
``--interface``, python-can resolves the bus itself from ``CAN_INTERFACE``/``CAN_CHANNEL``/
``CAN_BITRATE``/``CAN_CONFIG`` and ``~/.canrc``/``~/.can``/``/etc/can.conf``; ``--channel`` and
``--bus-arg`` still take precedence there.

Own frames: on a real CAN bus (and on SocketCAN, the hub and ``virtual``) a node does not receive
the frames it sends itself. ``udp_multicast`` echoes them back to the sender, so a node that might
run on it filters with :class:`OwnFrameFilter` (cheap enough to use everywhere).

Every failure to open a bus becomes one :class:`BusConfigError` line naming the interface and
channel, the reason, and what to try.

A bus lost while running (the hub stopped) is the node's concern only if it asks for it: with
``open_bus(cfg, reconnect=True)`` the node gets a :class:`ReconnectingBus` that reports the loss and
reconnects when the bus is back, as the node CLIs do on the hub.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import re
import socket
from collections.abc import Iterable
from dataclasses import dataclass

import can

from dbc.bus.closing import close_bus
from dbc.bus.reconnecting import ReconnectingBus
from dbc.bus.remote_client import RemoteBusClient
from dbc.errors import DbcError

__all__ = [
    "BusConfig",
    "BusConfigError",
    "OwnFrameFilter",
    "ReconnectingBus",
    "add_bus_arguments",
    "bus_config_from_args",
    "close_bus",
    "ignores_own_frames",
    "open_bus",
    "parse_bus_arg",
]

# The one interface known to hand a sender its own frames back (python-can's own warning says so).
_ECHO_INTERFACES = frozenset({"udp_multicast"})
# Keys that are can.Bus parameters of their own; letting --bus-arg set them would silently fight the flags.
_RESERVED_KEYS = frozenset({"interface", "bustype", "channel", "ignore_config", "config_context", "context"})
_INT_RE = re.compile(r"[+-]?(\d+|0[xX][0-9a-fA-F]+)")
_FLOAT_RE = re.compile(r"[+-]?(\d+\.\d*|\.\d+|\d+)([eE][+-]?\d+)?")
_KEY_RE = re.compile(r"[A-Za-z_]\w*")
_VCAN_HINT = ("on Linux create it with 'sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && "
              "sudo ip link set up vcan0', or use the rig's hub (--interface remote --channel URL)")


class BusConfigError(DbcError):
    """A bus description is malformed or the bus cannot be opened; the message is one line for the user."""


@dataclass(frozen=True)
class BusConfig:
    """Which python-can bus a node opens; ``interface=None`` defers to python-can's own configuration."""

    interface: str | None = None
    channel: str | None = None
    kwargs: tuple[tuple[str, object], ...] = ()

    def describe(self) -> str:
        """One line for logs and error messages, e.g. ``remote ws://127.0.0.1:54701/ (bitrate=500000)``."""
        head = self.interface if self.interface is not None else "python-can configuration"
        parts = [head]
        if self.channel is not None:
            parts.append(str(self.channel))
        if self.kwargs:
            parts.append("(" + ", ".join(f"{k}={v!r}" if isinstance(v, str) else f"{k}={v}"
                                         for k, v in self.kwargs) + ")")
        return " ".join(parts)

    def kwargs_dict(self) -> dict[str, object]:
        """The keyword arguments as a dict (later duplicates already won in :func:`bus_config_from_args`)."""
        return dict(self.kwargs)


def _parse_value(text: str) -> object:
    """``'500000'`` -> 500000, ``'0x7ff'`` -> 2047, ``'2.5'`` -> 2.5, ``'true'``/``'false'`` -> bool, else str."""
    low = text.strip().lower()
    if low in ("true", "yes", "on"):
        return True
    if low in ("false", "no", "off"):
        return False
    if _INT_RE.fullmatch(text.strip()):
        return int(text.strip(), 0) if low.startswith(("0x", "+0x", "-0x")) else int(text.strip(), 10)
    if _FLOAT_RE.fullmatch(text.strip()):
        return float(text)
    return text


def parse_bus_arg(text: str) -> tuple[str, object]:
    """Parse one ``KEY=VALUE`` of ``--bus-arg``; raises :class:`argparse.ArgumentTypeError` (one line)."""
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not _KEY_RE.fullmatch(key):
        raise argparse.ArgumentTypeError(f"--bus-arg expects KEY=VALUE (e.g. bitrate=500000), got '{text}'")
    if key in _RESERVED_KEYS:
        raise argparse.ArgumentTypeError(f"--bus-arg {key}=... is not allowed; use --interface / --channel")
    return key, _parse_value(value)


DEFAULT_HUB_URL = "ws://127.0.0.1:54701/"
"""Where ``rig bus`` listens by default (python-can-remote's port): ``--interface remote`` without
``--channel`` joins it, so a node started by hand needs no URL typed out."""


def add_bus_arguments(parser: argparse.ArgumentParser, default_interface: str | None = None) -> None:
    """Add ``--interface``, ``--channel`` and repeatable ``--bus-arg KEY=VALUE`` (dests ``bus_*``)."""
    group = parser.add_argument_group(
        "CAN bus",
        "Which python-can bus this process joins. Without --interface, python-can's own configuration "
        "is used: the environment (CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE, CAN_CONFIG) and the files "
        "~/.canrc, ~/.can, /etc/can.conf. With --interface, only these flags count.")
    default_note = f" (default: {default_interface})" if default_interface else " (default: python-can configuration)"
    group.add_argument("--interface", dest="bus_interface", default=default_interface, metavar="NAME",
                       help="python-can interface: remote (the rig's hub), socketcan, udp_multicast, virtual, "
                            "pcan, kvaser, ..." + default_note)
    group.add_argument("--channel", dest="bus_channel", default=None, metavar="CHANNEL",
                       help="interface channel: the hub URL ws://127.0.0.1:PORT/ for remote (default "
                            f"{DEFAULT_HUB_URL}, where 'rig bus' listens), vcan0/can0 for socketcan, a multicast "
                            "group for udp_multicast")
    group.add_argument("--bus-arg", dest="bus_args", action="append", type=parse_bus_arg, default=[],
                       metavar="KEY=VALUE",
                       help="interface keyword argument, repeatable; numbers and true/false are typed "
                            "(e.g. --bus-arg bitrate=500000 --bus-arg fd=false)")


def bus_config_from_args(ns: argparse.Namespace) -> BusConfig:
    """Build the :class:`BusConfig` from a namespace parsed with :func:`add_bus_arguments`."""
    merged: dict[str, object] = {}
    for item in getattr(ns, "bus_args", None) or []:
        try:
            key, value = parse_bus_arg(item) if isinstance(item, str) else item
        except argparse.ArgumentTypeError as exc:
            raise BusConfigError(str(exc)) from None
        merged[key] = value  # the last --bus-arg for a key wins, like any repeated flag
    interface = getattr(ns, "bus_interface", None) or None
    channel = getattr(ns, "bus_channel", None) or None
    if interface == "remote" and channel is None:
        channel = DEFAULT_HUB_URL
    return BusConfig(interface=interface, channel=channel, kwargs=tuple(merged.items()))


def ignores_own_frames(cfg: BusConfig) -> bool:
    """True if this bus is known not to deliver a node's own frames back to it.

    False for ``udp_multicast`` (every sender hears itself), for ``receive_own_messages=True``, and
    when python-can's configuration picks the interface (unknown here): then filter with
    :class:`OwnFrameFilter`.
    """
    if cfg.kwargs_dict().get("receive_own_messages") is True:
        return False
    return cfg.interface is not None and cfg.interface not in _ECHO_INTERFACES


class OwnFrameFilter:
    """Drops received frames whose IDs this node sends itself (needed on udp_multicast, harmless elsewhere).

    On a CAN bus exactly one node sends a given ID, so a frame with one of our own IDs can only be our
    own echo.
    """

    __slots__ = ("own_ids",)

    def __init__(self, own_ids: Iterable[int]) -> None:
        self.own_ids: frozenset[int] = frozenset(int(i) for i in own_ids)

    def keep(self, msg: can.Message) -> bool:
        """True if ``msg`` came from another node."""
        return msg.arbitration_id not in self.own_ids


def _explain(cfg: BusConfig, exc: BaseException) -> str:
    """The reason and what to try, as one line."""
    reason = " ".join(f"{type(exc).__name__}: {exc}".split())
    if isinstance(exc, ConnectionRefusedError):
        return f"nothing listens at {cfg.channel} (connection refused); start the hub with 'rig bus' or check --channel"
    if isinstance(exc, socket.gaierror):
        return f"cannot resolve the host in {cfg.channel} ({exc.strerror}); check --channel"
    if isinstance(exc, OSError) and cfg.interface == "socketcan" and exc.errno in (errno.ENODEV, errno.ENXIO):
        return f"no SocketCAN device {cfg.channel!r} ({exc.strerror}); {_VCAN_HINT}"
    if isinstance(exc, OSError) and cfg.interface == "socketcan" and exc.errno == errno.EAFNOSUPPORT:
        return f"this kernel has no SocketCAN support ({exc.strerror}); {_VCAN_HINT}"
    if "msgpack" in str(exc):
        return f"{reason}; udp_multicast needs the msgpack package (pip install msgpack)"
    if cfg.interface is None and "Unknown interface type" in str(exc):
        return ("no --interface given and python-can found none in its configuration (CAN_INTERFACE, ~/.canrc); "
                "pass e.g. --interface remote --channel ws://127.0.0.1:54701/")
    if cfg.interface == "remote" and type(exc).__name__ == "WebsocketClosed":
        return f"the hub at {cfg.channel} refused the connection ({reason}); check --bus-arg values"
    return f"{reason}; check --interface, --channel and --bus-arg"


def open_bus(cfg: BusConfig, *, receive_own_messages: bool | None = None, reconnect: bool = False) -> can.BusABC:
    """Open the bus described by ``cfg``; any failure is a one-line :class:`BusConfigError`.

    ``receive_own_messages`` overrides the config when given (udp_multicast refuses True). For the
    ``remote`` interface Nagle's algorithm is switched off on the client socket: a control cycle sends
    several small frames back to back and they should not wait for each other's ACKs.

    ``reconnect=True`` returns a :class:`ReconnectingBus`: the first open must still succeed (a wrong URL
    at start is this same immediate error), but a bus lost later (the hub stopped) is reported on stderr
    and reopened with this same configuration when it is back, instead of raising from ``send``/``recv``.
    """
    if reconnect:
        return ReconnectingBus(lambda: open_bus(cfg, receive_own_messages=receive_own_messages), cfg.describe())
    where = cfg.describe()
    if cfg.interface is not None and cfg.interface not in can.VALID_INTERFACES:
        raise BusConfigError(f"cannot open CAN bus {where}: unknown interface '{cfg.interface}'; "
                             f"choose one of: {', '.join(sorted(can.VALID_INTERFACES))}")
    if cfg.interface == "remote" and not cfg.channel:
        raise BusConfigError("cannot open CAN bus remote: no hub URL; pass --channel ws://127.0.0.1:PORT/ "
                             "(the line 'rig bus' prints)")
    kwargs = cfg.kwargs_dict()
    if receive_own_messages is not None:
        kwargs["receive_own_messages"] = receive_own_messages
    try:
        if cfg.interface == "remote":  # can_remote's client with a faster wire path (dbc.bus.remote_client)
            bus = RemoteBusClient(str(cfg.channel), **kwargs)
        else:
            bus = can.Bus(channel=cfg.channel, interface=cfg.interface, ignore_config=cfg.interface is not None,
                          **kwargs)
    except Exception as exc:  # python-can and its plugins raise anything from OSError to AssertionError
        raise BusConfigError(f"cannot open CAN bus {where}: {_explain(cfg, exc)}") from exc
    sock = getattr(bus, "socket", None)
    if cfg.interface == "remote" and isinstance(sock, socket.socket):
        with contextlib.suppress(OSError):  # an optimisation only
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return bus
