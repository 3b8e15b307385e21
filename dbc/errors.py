"""The error hierarchy of the ``dbc`` package.

Every error the CAN contract raises derives from :class:`DbcError`, so a node can
catch one type at its boundary. Bad frames received from the bus are *not* errors:
:func:`dbc.codec.decode` reports them through a validity flag instead, because a
receiver must keep running when the bus carries garbage.
"""

from __future__ import annotations

__all__ = ["CodecError", "DbcError", "DbcFileError", "SignalRangeError", "UnknownMessageError"]


class DbcError(Exception):
    """Base class of every error raised by the ``dbc`` package."""


class DbcFileError(DbcError):
    """The DBC file cannot be read, does not parse, or breaks the contract's rules.

    The message is one line naming the file and the problem.
    """


class UnknownMessageError(DbcError, KeyError):
    """A message name or frame ID that the DBC does not define.

    Also a :class:`KeyError`, since it is raised by look-ups.
    """

    def __str__(self) -> str:
        # KeyError quotes its argument; a plain message reads better in logs.
        return str(self.args[0]) if self.args else ""


class CodecError(DbcError):
    """A frame cannot be encoded from the given values (programming or range error)."""


class SignalRangeError(CodecError, ValueError):
    """A physical value lies outside the signal's DBC minimum/maximum (or is not finite)."""
