"""``--dbc PATH``: which DBC a command reads, for every node and tool that takes one.

The default is the project's ``dbc/suspension.dbc``. A user's own variant (an extra message, other
IDs, longer cycle times) is loaded with the same strict checks; each node then asks the contract for
what it needs (:meth:`dbc.contract_types.Contract.require`), so a file that lacks a signal is refused
in one line that names it.
"""

from __future__ import annotations

import argparse

from dbc.contract import DBC_PATH, Contract, default_contract, load_contract


def add_dbc_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--dbc PATH`` (default: the project's DBC)."""
    parser.add_argument("--dbc", metavar="PATH", default=None,
                        help=f"the bus's DBC file (default: {DBC_PATH.parent.name}/{DBC_PATH.name}, the project's)")


def contract_from_args(args: argparse.Namespace) -> Contract:
    """The contract of ``--dbc`` (parsed and checked), or the project's own."""
    path = getattr(args, "dbc", None)
    return default_contract() if path is None else load_contract(path)
