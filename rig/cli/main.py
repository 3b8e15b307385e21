"""The ``rig`` command: one parser, each command group added by its module in :mod:`rig.cli`.

    bench    run, up, bus, decode, scenarios, matrix   (rig.cli.bench)
    corpus   corpus                                     (rig.cli.corpus)
    sensor   dataset, train, evaluate-sensor, ...       (rig.cli.sensor)
    comfort  evaluate-comfort, tune                     (rig.cli.comfort)
    faults   inject, campaign                           (rig.cli.inject, rig.cli.campaign)
    report   report, demo                               (rig.cli.report)
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.cli import OneLineArgumentParser, run_cli
from plant.errors import PlantError
from rig.cli.bench import add_bench_commands, add_matrix_commands
from rig.cli.campaign import add_campaign_commands
from rig.cli.comfort import add_comfort_commands
from rig.cli.corpus import add_corpus_commands
from rig.cli.inject import add_inject_commands
from rig.cli.report import add_report_commands
from rig.cli.sensor import add_sensor_commands
from rig.cli.tune import add_tune_command


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineArgumentParser(prog="rig", description="The bench: scenarios, datasets, evaluation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    add_bench_commands(sub)
    add_corpus_commands(sub)
    add_sensor_commands(sub)
    add_comfort_commands(sub)
    add_tune_command(sub)
    add_inject_commands(sub)
    add_campaign_commands(sub)
    add_report_commands(sub)
    add_matrix_commands(sub)
    args = parser.parse_args(argv)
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
