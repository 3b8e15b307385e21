"""Security: every listening socket is on loopback unless the user names a host (and is warned); models are ONNX.

Listeners in the project: the CAN hub (``rig bus``, ``python -m rig.bench.hub``, the bench's own hub) and
the dask LocalCluster of ``rig tune``. Nodes, the logger and ``rig tune --scheduler`` only connect.
The hub's loopback default is tested in tests/test_hub.py; here: the warning for another host, the
``rig bus`` command, the sockets the tuning cluster really opens, and how models load.
"""

from __future__ import annotations

import ipaddress
import os
import pickle
import re
import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest

from ecu.errors import ModelError
from ecu.virtual_sensor import VirtualSensor
from rig.bench.hub import READY_PREFIX, Hub

ROOT = Path(__file__).resolve().parent.parent
ALL_INTERFACES = str(ipaddress.IPv4Address(0))  # the unspecified address, reachable from other machines


def _listening(pids: list[int]) -> list[str]:
    """IP addresses that these processes listen on (TCP)."""
    out = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="tcp")
        except psutil.Error:
            continue
        out += [c.laddr.ip for c in conns if c.status == psutil.CONN_LISTEN]
    return out


def test_hub_on_loopback_says_nothing_and_elsewhere_warns_in_one_line(capfd: pytest.CaptureFixture[str]) -> None:
    for host in ("127.0.0.1", "localhost"):
        with Hub(host=host):
            pass
    assert capfd.readouterr().err == ""
    with Hub(host=ALL_INTERFACES) as hub:
        assert _listening([os.getpid()]).count(ALL_INTERFACES) >= 1
        assert hub.url == f"ws://127.0.0.1:{hub.port}/"  # clients on this machine still reach it
    lines = capfd.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning:") and ALL_INTERFACES in lines[0], lines
    assert "other machines" in lines[0]


@pytest.mark.parametrize("host", [None, ALL_INTERFACES], ids=["default", "all-interfaces"])
def test_rig_bus_listens_on_loopback_by_default_and_warns_otherwise(host: str | None) -> None:
    argv = [sys.executable, "-m", "rig", "bus", "--port", "0"] + (["--host", host] if host else [])
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline().strip()
        assert re.fullmatch(re.escape(READY_PREFIX) + r"ws://127\.0\.0\.1:\d+/", line), line
        addresses = _listening([proc.pid])
        assert addresses == (["127.0.0.1"] if host is None else [ALL_INTERFACES]), addresses
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    lines = err.splitlines()
    if host is None:
        assert lines == []
    else:
        assert len(lines) == 1 and "warning" in lines[0] and ALL_INTERFACES in lines[0], err


class _Stop(Exception):
    pass


def test_tune_cluster_listens_on_loopback_only(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    dd = pytest.importorskip("dask.distributed")
    from rig.comfort.tuning import Setting, tune

    seen: dict[str, list[str]] = {}

    class Probe(dd.LocalCluster):  # the cluster tune() starts, inspected once it is up
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            try:
                me = psutil.Process()
                seen["addresses"] = _listening([me.pid, *(p.pid for p in me.children(recursive=True))])
                seen["scheduler"] = [self.scheduler_address]
            finally:
                self.close()
            raise _Stop

    monkeypatch.setattr(dd, "LocalCluster", Probe)
    with pytest.raises(_Stop):
        tune([Setting(1.0, 1000.0, 6000.0)], tmp_path, roads=("cleats",), speeds=(20.0,), workers=1)
    assert seen["scheduler"][0].startswith("tcp://127.0.0.1:")
    assert len(seen["addresses"]) >= 3  # scheduler, nanny, worker; no dashboard
    assert all(ipaddress.ip_address(a).is_loopback for a in seen["addresses"]), seen["addresses"]


def test_models_load_only_as_onnx(tmp_path: Path) -> None:
    # a pickle named like a model is refused, not unpickled
    sneaky = tmp_path / "model.onnx"
    sneaky.write_bytes(pickle.dumps({"weights": [1.0, 2.0]}))
    with pytest.raises(ModelError, match="not a loadable ONNX model"):
        VirtualSensor.load(sneaky)
    # no code path deserialises anything but ONNX: no pickle, joblib, dill or unsafe torch.load
    unsafe = re.compile(r"\bimport (pickle|joblib|dill|cloudpickle)\b|\bfrom (pickle|joblib|dill|cloudpickle) import"
                        r"|allow_pickle\s*=\s*True|torch\.jit\.load|\bpickle\.loads?\(")
    for package in ("dbc", "ecu", "plant", "rig"):
        for path in (ROOT / package).rglob("*.py"):
            text = path.read_text()
            assert not unsafe.search(text), f"{path.relative_to(ROOT)}: {unsafe.search(text).group()}"
            for call in re.findall(r"torch\.load\([^)]*\)", text):
                assert "weights_only=True" in call, f"{path.relative_to(ROOT)}: {call}"
    shipped = {p.suffix for p in (ROOT / "ecu" / "models").rglob("*") if p.is_file()}
    assert ".onnx" in shipped and not shipped & {".pt", ".pth", ".pkl", ".pickle", ".joblib", ".npy", ".npz"}


def test_the_ecu_runtime_imports_no_torch() -> None:
    code = "import sys, ecu.cli, ecu.virtual_sensor, ecu.node; print(sorted(m for m in sys.modules if m == 'torch'))"
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_a_second_sweep_on_the_machine_takes_no_fixed_port(capfd: pytest.CaptureFixture[str]) -> None:
    """The scheduler's HTTP routes take a free loopback port, so a sweep started while another runs (or while
    anything holds distributed's default 8787) neither collides nor warns on stderr."""
    import contextlib
    import socket

    from rig.dist.cluster import dask_client

    holder = socket.socket()
    with contextlib.suppress(OSError):  # already held (by another sweep) is the case under test too
        holder.bind(("127.0.0.1", 8787))  # as the other sweep's scheduler would
    try:
        with dask_client(workers=1) as client:
            assert client.submit(int, "41").result() + 1 == 42
            port = client.cluster.scheduler.http_server.port
    finally:
        holder.close()
    assert port != 8787 and "8787" not in capfd.readouterr().err
