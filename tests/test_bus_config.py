"""How nodes get their bus: flags -> BusConfig -> open_bus, and one-line errors when that fails."""

from __future__ import annotations

import argparse
import os
import socket
import uuid

import can
import pytest

from dbc.bus.config import (
    BusConfig,
    BusConfigError,
    OwnFrameFilter,
    add_bus_arguments,
    bus_config_from_args,
    close_bus,
    ignores_own_frames,
    open_bus,
)
from rig.bench.hub import Hub


def parse(*argv: str, default_interface: str | None = None) -> BusConfig:
    parser = argparse.ArgumentParser(prog="node")
    add_bus_arguments(parser, default_interface=default_interface)
    return bus_config_from_args(parser.parse_args(list(argv)))


def free_port() -> int:
    """A port nothing listens on (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def assert_one_line(exc: BaseException, *words: str) -> None:
    text = str(exc)
    assert "\n" not in text and text.strip() == text and text
    for w in words:
        assert w in text, text


def test_bus_args_are_typed_and_round_trip() -> None:
    cfg = parse("--interface", "socketcan", "--channel", "vcan0", "--bus-arg", "bitrate=500000",
                "--bus-arg", "fd=false", "--bus-arg", "gain=2.5", "--bus-arg", "mask=0x7FF",
                "--bus-arg", "name=abc", "--bus-arg", "receive_own_messages=True")
    assert cfg == BusConfig("socketcan", "vcan0", (("bitrate", 500000), ("fd", False), ("gain", 2.5),
                                                   ("mask", 0x7FF), ("name", "abc"),
                                                   ("receive_own_messages", True)))
    assert type(cfg.kwargs[0][1]) is int and cfg.kwargs[1][1] is False
    assert cfg.describe() == "socketcan vcan0 (bitrate=500000, fd=False, gain=2.5, mask=2047, name='abc', " \
                             "receive_own_messages=True)"


def test_defaults_and_last_duplicate_wins() -> None:
    assert parse() == BusConfig(None, None, ())
    assert parse(default_interface="remote").interface == "remote"
    assert parse("--interface", "remote").channel == "ws://127.0.0.1:54701/"  # rig bus's default hub
    assert parse("--interface", "remote", "--channel", "ws://127.0.0.1:9/").channel == "ws://127.0.0.1:9/"
    assert parse("--interface", "virtual").channel is None  # no default for other interfaces
    assert parse("--bus-arg", "bitrate=250000", "--bus-arg", "bitrate=500000").kwargs == (("bitrate", 500000),)
    assert "python-can configuration" in parse().describe()


@pytest.mark.parametrize("bad", ["bitrate", "=5", "channel=vcan1", "1x=2"])
def test_malformed_bus_arg_is_a_one_line_usage_error(bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        parse("--bus-arg", bad)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "--bus-arg" in err[-1] and "Traceback" not in "".join(err)


def test_open_virtual_bus_sends_between_two_instances() -> None:
    cfg = BusConfig("virtual", f"test-{uuid.uuid4().hex}")
    a, b = open_bus(cfg), open_bus(cfg)
    try:
        a.send(can.Message(arbitration_id=0x123, data=b"\xde\xad", is_extended_id=False))
        got = b.recv(1.0)
        assert got is not None and got.arbitration_id == 0x123 and bytes(got.data) == b"\xde\xad"
        assert a.recv(0.05) is None  # no own frames by default
    finally:
        close_bus(a)
        close_bus(b)


def test_receive_own_messages_override() -> None:
    bus = open_bus(BusConfig("virtual", f"test-{uuid.uuid4().hex}"), receive_own_messages=True)
    try:
        bus.send(can.Message(arbitration_id=0x10, data=b"\x01", is_extended_id=False))
        assert bus.recv(1.0) is not None
    finally:
        close_bus(bus)


def test_without_interface_python_can_environment_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", f"env-{uuid.uuid4().hex}")
    bus = open_bus(BusConfig())
    try:
        assert isinstance(bus, can.interfaces.virtual.VirtualBus)
        assert bus.channel_id == os.environ["CAN_CHANNEL"]
    finally:
        close_bus(bus)


def test_unknown_interface_is_one_line_naming_it_and_the_choices() -> None:
    with pytest.raises(BusConfigError) as info:
        open_bus(BusConfig("nosuchcan", "x"))
    assert_one_line(info.value, "nosuchcan", "virtual", "remote")


def test_remote_to_a_closed_port_is_one_line_not_a_traceback() -> None:
    url = f"ws://127.0.0.1:{free_port()}/"
    with pytest.raises(BusConfigError) as info:
        open_bus(BusConfig("remote", url))
    assert_one_line(info.value, url, "connection refused", "rig bus")


def test_remote_without_url_says_what_to_pass() -> None:
    with pytest.raises(BusConfigError) as info:
        open_bus(BusConfig("remote", None))
    assert_one_line(info.value, "--channel")


def test_missing_socketcan_device_is_one_line() -> None:
    try:
        bus = open_bus(BusConfig("socketcan", "vcan9"))
    except BusConfigError as exc:
        assert_one_line(exc, "vcan9", "ip link add")
    else:
        close_bus(bus)
        pytest.skip("this machine has a vcan9 device")


def test_remote_bus_through_the_hub_and_close_after_hub_is_gone() -> None:
    with Hub() as hub:
        a, b = open_bus(BusConfig("remote", hub.url)), open_bus(BusConfig("remote", hub.url))
        a.send(can.Message(arbitration_id=0x321, data=b"\x01\x02", is_extended_id=False))
        got = b.recv(2.0)
        assert got is not None and got.arbitration_id == 0x321
        close_bus(a)
    close_bus(b)  # the hub closed the connection first: must not raise
    assert b._is_shutdown


def test_own_frames() -> None:
    assert ignores_own_frames(BusConfig("remote", "ws://127.0.0.1:1/"))
    assert ignores_own_frames(BusConfig("virtual"))
    assert not ignores_own_frames(BusConfig("udp_multicast"))
    assert not ignores_own_frames(BusConfig("virtual", None, (("receive_own_messages", True),)))
    assert not ignores_own_frames(BusConfig())  # python-can's configuration decides: unknown
    f = OwnFrameFilter([0x100, 0x101])
    assert not f.keep(can.Message(arbitration_id=0x100))
    assert f.keep(can.Message(arbitration_id=0x200))
