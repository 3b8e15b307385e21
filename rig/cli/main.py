"""The ``rig`` command: one parser, each command group added by its module in :mod:`rig.cli`.

    bench    run, up, bus, decode, scenarios, matrix   (rig.cli.bench)
    corpus   corpus                                     (rig.cli.corpus)
    sensor   dataset, train, evaluate-sensor, ...       (rig.cli.sensor)
    comfort  evaluate-comfort, tune                     (rig.cli.comfort)
    faults   inject, campaign                           (rig.cli.inject, rig.cli.campaign)
    report   report, demo                               (rig.cli.report)
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence

from common.cli import OneLineArgumentParser, run_cli
from plant.errors import PlantError

GROUPS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("rig.cli.bench", "add_bench_commands", ("run", "up", "bus", "decode", "log")),
    ("rig.cli.dashboard", "add_dashboard_command", ("dashboard",)),
    ("rig.cli.corpus", "add_corpus_commands", ("corpus",)),
    ("rig.cli.sensor", "add_sensor_commands", ("dataset", "train", "evaluate-sensor", "sensor-study")),
    ("rig.cli.comfort", "add_comfort_commands", ("evaluate-comfort",)),
    ("rig.cli.tune", "add_tune_command", ("tune",)),
    ("rig.cli.inject", "add_inject_commands", ("inject",)),
    ("rig.cli.campaign", "add_campaign_commands", ("campaign",)),
    ("rig.cli.report", "add_report_commands", ("report", "demo")),
    ("rig.cli.bench", "add_matrix_commands", ("scenarios", "matrix")),
)
"""(module, function, the commands it adds), in the order of ``rig --help``."""


def _groups_for(argv: Sequence[str]) -> list[tuple[str, str, tuple[str, ...]]]:
    """Only the group of the command asked for, so a command's start (and its refusals) stay fast.

    Each group imports what its options need (the DBC, the road registry, the fault kinds, ...);
    building all of them costs about a second before the first line of work. ``rig``, ``rig --help``
    or an unknown command builds every group, so help and "invalid choice" list them all.
    """
    first = next((a for a in argv if not a.startswith("-")), None)
    chosen = [g for g in GROUPS if first in g[2]]
    return chosen or list(GROUPS)


def build_parser(argv: Sequence[str] = ()) -> OneLineArgumentParser:
    """The ``rig`` parser with the group of ``argv``'s command (every group when there is none)."""
    parser = OneLineArgumentParser(prog="rig", description="The bench: scenarios, datasets, evaluation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    for module, function, _commands in _groups_for(argv):
        getattr(importlib.import_module(module), function)(sub)
    return parser


def _main(argv: Sequence[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(argv).parse_args(argv)
    return int(args.func(args))


def main(argv: Sequence[str] | None = None) -> int:
    from dbc.errors import DbcError
    from ecu.errors import EcuError
    from rig.bench.launcher import LaunchError
    from rig.errors import RigError

    return run_cli(_main, argv, (PlantError, DbcError, EcuError, RigError), "rig",
                   runtime_errors=(LaunchError,))


if __name__ == "__main__":
    sys.exit(main())
