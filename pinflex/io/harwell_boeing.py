"""Harwell-Boeing matrix files: the Fortran formats of the header and the reader.

``.rb``, ``.hb``, ``.rsa``, ``.rua``: assembled real matrices ``RUA`` (unsymmetric) and
``RSA`` (symmetric, one triangle stored, as written by Ansys ``HBMAT``), read by a small
reader of our own that parses the Fortran formats of the header, e.g. ``(16I5)``,
``(4E20.12)``, ``(1P,3D25.16)`` (``scipy.io.hb_read`` refuses ``RSA``).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse
from numpy.typing import NDArray

from pinflex.errors import InputFileError
from pinflex.io.numbers import check_order, parse_float, parse_int, read_lines

__all__ = ["read_harwell_boeing"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _FortranFormat:
    """A Fortran edit descriptor ``(rIw)`` or ``(rEw.d)``: ``per_line`` fields of ``width``."""

    per_line: int
    width: int


_FORMAT = re.compile(r"^\(?\s*(?:\d*P\s*,?\s*)?(\d*)\s*([IEDFG])\s*(\d+)(?:\.\d+)?(?:E\d+)?\s*\)?$")


def _fortran_format(text: str, path: Path) -> _FortranFormat:
    match = _FORMAT.match(text.strip().upper())
    if not match:
        raise InputFileError(f"{path}: unsupported Fortran format {text.strip()!r}")
    return _FortranFormat(per_line=int(match.group(1) or 1), width=int(match.group(3)))


_REAL = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[EDed]?[+-]?\d+)?$")


def _fixed_fields(
    lines: Sequence[str], fmt: _FortranFormat, count: int, real: bool = False
) -> list[str]:
    """Split data lines into fields of the Fortran format.

    Integers are read by column position. Reals are split on blanks when every token of the
    line is one number (tolerating writers, scipy's among them, whose field width differs
    from the declared one) and by column position otherwise (touching fields).
    """
    fields: list[str] = []
    for line in lines:
        tokens = line.split()
        if real and len(tokens) <= fmt.per_line and all(_REAL.match(t) for t in tokens):
            row = tokens
        else:
            row = [line[j * fmt.width : (j + 1) * fmt.width] for j in range(fmt.per_line)]
        for field in row:
            if field.strip():
                fields.append(field)
            if len(fields) == count:
                return fields
    return fields


def read_harwell_boeing(path: str | Path) -> FloatArray:
    """Read an assembled real Harwell-Boeing matrix (``RUA`` or ``RSA``).

    Header: title and key (line 1); card counts ``TOTCRD PTRCRD INDCRD VALCRD RHSCRD``
    (line 2); ``MXTYPE NROW NCOL NNZERO NELTVL`` (line 3); pointer, index, value and RHS
    formats (line 4); an RHS line if ``RHSCRD > 0``. Pointers and indices are 1-based,
    column-compressed. ``RSA`` stores one triangle (the lower one by convention); the full
    symmetric matrix is returned.

    Args:
        path: File to read.

    Returns:
        (nrow, ncol) dense matrix.

    Raises:
        InputFileError: Unreadable file, unsupported type or inconsistent data.

    """
    p = Path(path)
    lines = read_lines(p)
    if len(lines) < 4:
        raise InputFileError(f"{p}: Harwell-Boeing header is shorter than 4 lines")
    counts = lines[1].split()
    if len(counts) < 4:
        raise InputFileError(f"{p}: Harwell-Boeing line 2 needs the four card counts")
    ptrcrd, indcrd, valcrd = (parse_int(c, p, "card count") for c in counts[1:4])
    rhscrd = parse_int(counts[4], p, "card count") if len(counts) > 4 else 0
    mxtype = lines[2][:3].strip().upper()
    dims = lines[2][3:].split()
    if len(dims) < 3:
        raise InputFileError(f"{p}: Harwell-Boeing line 3 needs NROW NCOL NNZERO")
    nrow, ncol, nnz = (parse_int(d, p, "matrix size") for d in dims[:3])
    check_order(p, nrow, ncol)
    if not 0 <= nnz <= nrow * ncol:
        raise InputFileError(f"{p}: Harwell-Boeing NNZERO = {nnz} is not in 0..{nrow * ncol}")
    if mxtype not in ("RUA", "RSA"):
        raise InputFileError(
            f"{p}: Harwell-Boeing type {mxtype!r} not supported; expected RUA or RSA "
            "(assembled real)"
        )
    formats = re.findall(r"\([^)]*\)", lines[3])
    if len(formats) < 3:
        raise InputFileError(f"{p}: Harwell-Boeing line 4 needs pointer, index, value formats")
    ptr_fmt, ind_fmt, val_fmt = (_fortran_format(f, p) for f in formats[:3])
    start = 5 if rhscrd > 0 else 4
    blocks = []
    for n_cards in (ptrcrd, indcrd, valcrd):
        blocks.append(lines[start : start + n_cards])
        start += n_cards
    ptr = [parse_int(f, p, "pointer") for f in _fixed_fields(blocks[0], ptr_fmt, ncol + 1)]
    ind = [parse_int(f, p, "row index") for f in _fixed_fields(blocks[1], ind_fmt, nnz)]
    val_fields = _fixed_fields(blocks[2], val_fmt, nnz, real=True)
    val = [parse_float(f, p, "value") for f in val_fields]
    if len(ptr) != ncol + 1 or len(ind) != nnz or len(val) != nnz:
        raise InputFileError(
            f"{p}: Harwell-Boeing data has {len(ptr)} pointers, {len(ind)} indices, "
            f"{len(val)} values; header expects {ncol + 1}, {nnz}, {nnz}"
        )
    if ptr[0] != 1 or ptr[-1] != nnz + 1 or any(b < a for a, b in zip(ptr, ptr[1:], strict=False)):
        raise InputFileError(f"{p}: Harwell-Boeing column pointers are inconsistent")
    if any(not 1 <= r <= nrow for r in ind):
        raise InputFileError(f"{p}: Harwell-Boeing row index outside 1..{nrow}")
    cols = np.repeat(np.arange(ncol), np.diff(ptr))
    rows = np.asarray(ind) - 1
    a = scipy.sparse.coo_matrix((val, (rows, cols)), shape=(nrow, ncol)).toarray()
    if mxtype == "RSA":
        if nrow != ncol:
            raise InputFileError(f"{p}: symmetric (RSA) matrix is {nrow}x{ncol}, not square")
        if np.any(rows > cols) and np.any(rows < cols):
            raise InputFileError(f"{p}: RSA matrix stores entries of both triangles")
        a = a + a.T - np.diag(np.diag(a))
    return np.asarray(a, dtype=float)
