"""Shared pieces of the matrix readers: Fortran/Nastran numbers, lines, size limit."""

from __future__ import annotations

import re
from pathlib import Path

from pinflex.errors import InputFileError

__all__ = ["MAX_ORDER", "check_order", "one_line", "parse_float", "parse_int", "read_lines"]

#: Largest matrix order read (a super-element is 12 + its internal modes): 4000 x 4000
#: doubles are 128 MB, dense.
MAX_ORDER = 4000


def check_order(p: Path, nrow: int, ncol: int) -> None:
    """Refuse a matrix of ``nrow`` x ``ncol`` outside 1..:data:`MAX_ORDER` (InputFileError)."""
    if not (1 <= nrow <= MAX_ORDER and 1 <= ncol <= MAX_ORDER):
        raise InputFileError(f"{p}: a {nrow}x{ncol} matrix; a super-element matrix has "
                             f"1 to {MAX_ORDER} rows and columns")


def one_line(exc: BaseException) -> str:
    """An exception's message on one line of at most 200 characters."""
    return " ".join(str(exc).split())[:200] or type(exc).__name__


def read_lines(p: Path) -> list[str]:
    """The lines of a text file (latin-1); InputFileError if it cannot be read."""
    try:
        return p.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {exc.strerror or exc}") from None


_IMPLICIT_EXPONENT = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))([+-]\d+)$")


def parse_float(text: str, path: Path, what: str) -> float:
    """Parse a Fortran or Nastran real: ``1.5E+3``, ``1.5D+3``, ``1.5+3``, ``.5-2``."""
    s = text.strip().upper().replace("D", "E")
    match = _IMPLICIT_EXPONENT.match(s)
    if match:
        s = f"{match.group(1)}E{match.group(2)}"
    try:
        return float(s)
    except ValueError:
        raise InputFileError(f"{path}: {what}: {text.strip()!r} is not a number") from None


def parse_int(text: str, path: Path, what: str) -> int:
    """Parse an integer field; InputFileError naming ``what`` if it is not one."""
    try:
        return int(text.strip())
    except ValueError:
        raise InputFileError(f"{path}: {what}: {text.strip()!r} is not an integer") from None
