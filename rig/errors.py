"""The rig's error hierarchy: every error a command-line user can cause is a :class:`RigError`.

``rig`` turns each into one line on stderr and exit code 2 (:func:`common.cli.run_cli`); a test or a
library caller can catch the one base class.
"""

from __future__ import annotations


class RigError(Exception):
    """Bad input to a rig command: a file, folder or combination of options it cannot use."""
