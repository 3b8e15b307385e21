"""Reading the user's TOML files with one kind of error line for all of them.

Vehicle parameters (plant), controller parameters (ecu) and scenario files (plant) are TOML the
user writes by hand; each loader raises its own package's error, but the wording for a missing,
unreadable or malformed file is the same everywhere: ``<path>: <problem>``. It lives in ``dbc``
because that is the one package both nodes import.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any


def read_toml(path: str | Path, error: type[Exception]) -> dict[str, Any]:
    """The parsed document; any failure raises ``error`` with the path and the problem in one line."""
    try:
        with Path(path).open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise error(f"{path}: cannot read ({exc.strerror or exc})") from None


def read_toml_table(path: str | Path, name: str, error: type[Exception]) -> dict[str, Any]:
    """The ``[name]`` table of a parameter file, or its top-level keys when it has no such table.

    Keys outside a ``[name]`` table are an error (a typo must not be silently ignored), and so is
    a ``name`` that is not a table.
    """
    doc = read_toml(path, error)
    if name in doc:
        others = sorted(set(doc) - {name})
        if others:
            raise error(f"{path}: unknown key(s) {', '.join(others)} outside the [{name}] table")
    table = doc.get(name, doc)
    if not isinstance(table, dict):
        raise error(f"{path}: [{name}] must be a table of parameters")
    return table
