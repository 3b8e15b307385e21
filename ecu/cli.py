"""The ``ecu`` command.

    ecu inputs     the virtual sensor's input contract, in order, with units
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ecu.contract import INPUT_UNITS, VIRTUAL_SENSOR_INPUTS, VIRTUAL_SENSOR_TARGETS


class _Parser(argparse.ArgumentParser):
    """A usage error is one line that points at --help, exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _cmd_inputs() -> int:
    print("virtual-sensor inputs (ONNX input order):")
    for i, name in enumerate(VIRTUAL_SENSOR_INPUTS):
        print(f"  {i:2d}  {name:18s} [{INPUT_UNITS[name]}]")
    print("outputs: " + ", ".join(VIRTUAL_SENSOR_TARGETS) + " [m/s]")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="ecu", description="Suspension ECU: virtual sensor and damper control.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("inputs", help="print the virtual sensor's input/output contract")
    args = parser.parse_args(argv)
    if args.command == "inputs":
        return _cmd_inputs()
    return 2


if __name__ == "__main__":
    sys.exit(main())
