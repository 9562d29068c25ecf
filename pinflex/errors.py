"""Exceptions raised by pinflex.

Every error a user can cause is a :class:`PinflexError`. Its message is one line that names
the file, key, link, joint or frame concerned, what is wrong, and (where there is a choice)
the valid values. The command line prints that line and exits with status 2.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class PinflexError(Exception):
    """Base class of every error pinflex raises on bad input or an unanalysable model."""


class InputFileError(PinflexError):
    """A file is missing, unreadable or malformed (URDF, robot.yaml, flex.toml, matrices)."""


class ConfigError(PinflexError):
    """A key or value in flex.toml (or the equivalent Python argument) is invalid."""


class ModelError(PinflexError):
    """The robot description cannot be turned into a structural model."""


class ClosureError(PinflexError):
    """A loop closure cannot be closed at the requested pose."""


class AnalysisError(PinflexError):
    """The structural model cannot be analysed (nothing elastic, singular mass, ...)."""


class MissingExtraError(PinflexError):
    """An optional dependency is not installed; the message gives the install command."""


def choices(name: str, valid: Iterable[str], what: str, shown: int = 8) -> str:
    """The valid values an error names after an unknown ``name``, in parentheses.

    Those close to it (``difflib``: a misspelling) where there are some, else the first
    ``shown`` of ``valid`` under ``what``: ``(did you mean 'platform'?)``, ``(joints: a, b,
    ...)``.
    """
    valid = list(valid)
    close = difflib.get_close_matches(name, valid, n=3)
    if close:
        return f"(did you mean {' or '.join(map(repr, close))}?)"
    more = ", ..." if len(valid) > shown else ""
    return f"({what}: {', '.join(valid[:shown])}{more})"
