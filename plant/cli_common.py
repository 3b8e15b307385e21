"""Command-line plumbing shared by the project's commands: one-line errors, exit codes.

A user who types a wrong argument or points at a broken file gets one line on
stderr that says what is wrong and what to do, exit code 2, and no traceback.
Ctrl-C exits 130 with a one-line note; outputs are written atomically, so an
interrupted command leaves no half-written file behind.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line that points at --help."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def run_cli(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None,
            user_errors: tuple[type[BaseException], ...], prog: str) -> int:
    """Call ``main``; turn the user-facing errors into one line and exit code 2."""
    try:
        return main(argv)
    except user_errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
