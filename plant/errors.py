"""The plant's error hierarchy.

Every error a user can cause (a bad parameter file, an unknown road, a malformed
``.crg``) is a :class:`PlantError`; the command line turns it into one line on
stderr and exit code 2, so nothing below the CLI needs to know about exit codes.
"""

from __future__ import annotations


class PlantError(Exception):
    """Base of every error the plant reports to its user."""


class ParameterError(PlantError):
    """A vehicle or simulation parameter is missing, malformed or out of range."""


class RoadError(PlantError):
    """A road name, road file or road geometry is unusable."""


class ScenarioError(PlantError):
    """A scenario (speed, duration, steering input) cannot be simulated."""
