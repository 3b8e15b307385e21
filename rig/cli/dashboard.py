"""``rig dashboard``: the live web page of a bus (see :mod:`rig.dashboard.server`)."""

from __future__ import annotations

import argparse
import os

from rig.bench.hub import tcp_port

DEFAULT_DASHBOARD_PORT = 8050


def _cmd_dashboard(args: argparse.Namespace) -> int:
    from dbc.bus.config import bus_config_from_args
    from dbc.dbc_option import contract_from_args
    from rig.dashboard.server import DashboardOptions, serve_dashboard
    from rig.errors import RigError

    if not 1.0 <= args.update_hz <= 60.0:
        raise RigError(f"--update-hz must be within 1-60, got {args.update_hz:g}")
    contract = contract_from_args(args)
    cfg = bus_config_from_args(args)
    if args.nice:
        os.nice(args.nice)  # a viewer: the real-time nodes on this machine come first
    opt = DashboardOptions(host=args.host, port=args.port, update_hz=args.update_hz, window_s=args.window)
    try:
        return serve_dashboard(cfg, contract, opt, ready=lambda line: print(line, flush=True))
    except OSError as exc:  # the port is taken or the address is not ours
        raise RigError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}; choose another --port "
                       "(0 = any free port)") from None


def add_dashboard_arguments(p: argparse.ArgumentParser) -> None:
    """The page's own options (``rig up --dashboard`` passes them through)."""
    from common.cli import positive_float
    from dbc.bus.config import add_bus_arguments
    from dbc.dbc_option import add_dbc_argument

    p.add_argument("--port", type=tcp_port, default=DEFAULT_DASHBOARD_PORT,
                   help="TCP port of the page (default %(default)s; 0 = any free port, printed at start)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this machine only; anything else is reachable "
                        "from other machines)")
    p.add_argument("--window", type=positive_float, default=30.0, metavar="S",
                   help="seconds of history on the plots (default %(default)g)")
    p.add_argument("--update-hz", type=positive_float, default=12.5, metavar="HZ",
                   help="page updates per second (default %(default)g, 1-60)")
    p.add_argument("--nice", type=int, default=0, choices=range(20), metavar="N",
                   help="lower this process's CPU priority by N (0-19; default %(default)s); on a saturated "
                        "machine a niced page lags (docs/dashboard.md)")
    add_dbc_argument(p)
    add_bus_arguments(p)


def add_dashboard_command(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "dashboard", help="a live web page of the bus: signals, estimates vs truth, currents, ECU state, counters",
        description="Serve a web page (on 127.0.0.1, at /) that shows the bus live: any of the DBC's signals, the "
                    "virtual sensor's estimates against the bench's truth when truth frames are on the bus, the "
                    "commanded and applied damper currents, the ECU's state and fault flags as a timeline, a "
                    "running RMS az and a_w, bus load and frame and error counters. Open the printed URL in a "
                    "browser; the page needs no internet. Ctrl-C stops. Example: rig dashboard --interface remote "
                    "(rig bus's default hub).")
    add_dashboard_arguments(p)
    p.set_defaults(func=_cmd_dashboard)
