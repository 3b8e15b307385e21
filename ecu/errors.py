"""The ECU's error hierarchy: what its user can get wrong (models, parameters, arguments)."""

from __future__ import annotations


class EcuError(Exception):
    """Base of every error the ECU reports to its user."""


class ModelError(EcuError):
    """A virtual-sensor model is missing, malformed or breaks the I/O contract."""


class ControllerError(EcuError):
    """An unknown control law or a bad controller parameter."""
