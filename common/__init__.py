"""Small utilities every package may use: one-line-error command lines, stop signals, the user's TOML
files, atomic writes.

This package sits at the bottom beside ``dbc``: it imports nothing of the project's own, so the
plant, the ECU, the contract and the rig can all use it without a dependency between them.
"""

from . import deferred_mf4  # noqa: F401  (before python-can: see that module)
