"""Command-line plumbing shared by the project's commands: one-line errors, exit codes.

It lives in ``dbc`` because that is the one package both nodes may import
(the plant and the ECU never import each other).

A user who types a wrong argument or points at a broken file gets one line on
stderr that says what is wrong and what to do, exit code 2, and no traceback.
Ctrl-C exits 130 and SIGTERM 143, each with a one-line note; outputs are written atomically, so an
interrupted command leaves no half-written file behind.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable, Sequence

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


class Terminated(BaseException):
    """SIGTERM arrived: unwind like Ctrl-C, so temporary files are removed and logs flushed."""


def _on_sigterm(_signum: int, _frame: object) -> None:
    raise Terminated()


def milliseconds(text: str) -> float:
    """argparse type: a duration in milliseconds, 0..1000 (a one-line error otherwise)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected milliseconds (a number >= 0), got {text!r}") from None
    if not 0 <= value <= 1000:
        raise argparse.ArgumentTypeError(f"must be within 0..1000 ms, got {text}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (a one-line error otherwise)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return v


def non_negative(unit: str, must: str) -> Callable[[str], float]:
    """argparse type: a finite number >= 0 of ``unit``; ``must`` says the rule in the error ("... got X")."""
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number of {unit}") from None
        if not math.isfinite(v) or v < 0:
            raise argparse.ArgumentTypeError(f"{must}, got {text}")
        return v

    return parse


seconds_or_off = non_negative("seconds", "must be a number of seconds >= 0 (0: off)")
"""argparse type: a time constant >= 0 s, 0 meaning off."""


def off_or_at_least(minimum_s: float, why: str) -> Callable[[str], float]:
    """argparse type: 0 (off) or a time constant of at least ``minimum_s`` seconds; ``why`` says why not less."""
    def parse(text: str) -> float:
        v = seconds_or_off(text)
        if 0 < v < minimum_s:
            raise argparse.ArgumentTypeError(f"must be 0 (off) or at least {minimum_s:g} s ({why}), got {text}")
        return v

    return parse


def whole_number(minimum: int = 0) -> Callable[[str], int]:
    """argparse type: a whole number >= ``minimum`` (a one-line error otherwise)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be a whole number >= {minimum}, got {text}")
        return v

    return parse


class OneLineArgumentParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line that points at --help."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def run_cli(main: Callable[[Sequence[str] | None], int], argv: Sequence[str] | None,
            user_errors: tuple[type[BaseException], ...], prog: str,
            runtime_errors: tuple[type[BaseException], ...] = ()) -> int:
    """Call ``main``; turn the user-facing errors into one line and exit code 2.

    ``runtime_errors`` (a run that started but could not finish, such as a peer
    that stopped answering) also print one line, with exit code 1.

    SIGTERM is turned into an exception so that ``finally`` blocks and the atomic
    writers clean up exactly as on Ctrl-C.
    """
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return main(argv)
    except runtime_errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except user_errors as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except BrokenPipeError:
        return EXIT_OK
    finally:
        # put back the caller's handler, unless the command installed its own graceful one (a node's
        # stop flag): a second SIGTERM during shutdown must not turn a clean exit into a kill
        if signal.getsignal(signal.SIGTERM) is _on_sigterm:
            signal.signal(signal.SIGTERM, previous)
