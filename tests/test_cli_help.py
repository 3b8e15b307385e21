"""Every subcommand of plant, ecu and rig has a --help description, and every option with a default says it."""

from __future__ import annotations

import argparse
from collections.abc import Iterator

import pytest

from ecu.cli import build_parser as ecu_parser
from plant.cli import build_parser as plant_parser
from rig.cli.main import build_parser as rig_parser


def _walk(parser: argparse.ArgumentParser, path: tuple[str, ...]) -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield " ".join(path), parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, (*path, name))


PARSERS = [item for prog, build in (("plant", plant_parser), ("ecu", ecu_parser), ("rig", rig_parser))
           for item in _walk(build(), (prog,))]


@pytest.mark.parametrize(("command", "parser"), PARSERS, ids=[c for c, _ in PARSERS])
def test_help_describes_the_command_and_shows_its_defaults(command: str, parser: argparse.ArgumentParser) -> None:
    assert parser.description, f"'{command} --help' has no description"
    silent = [a.option_strings[0] for a in parser._actions
              if a.option_strings and not isinstance(a, argparse._HelpAction)
              and a.default not in (None, False, argparse.SUPPRESS, []) and "default" not in (a.help or "").lower()]
    assert not silent, f"'{command} --help' does not show the default of {', '.join(silent)}"
    parser.format_help()  # every %(default)s expands


def test_every_rig_command_is_in_one_group() -> None:
    names = {c.split()[1] for c, _ in PARSERS if c.startswith("rig ") and len(c.split()) == 2}
    from rig.cli.main import GROUPS

    assert names == {n for _, _, commands in GROUPS for n in commands}
