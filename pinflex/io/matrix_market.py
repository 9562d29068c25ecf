"""Matrix Market files (``.mtx``): a small reader of our own."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError
from pinflex.io.numbers import check_order, parse_float, parse_int, read_lines

__all__ = ["read_matrix_market"]

FloatArray = NDArray[np.float64]

_MM_FIELDS = ("real", "integer", "double")
_MM_SYMMETRY = ("general", "symmetric", "skew-symmetric")


def read_matrix_market(p: Path) -> FloatArray:
    """A real Matrix Market file (coordinate or array; general, symmetric, skew-symmetric).

    Read by a small reader of our own: scipy's C++ reader crashes the interpreter on some
    damaged files (seen with scipy 1.17 on a mutated header), a crash no caller can catch.
    """
    lines = read_lines(p)
    if not lines or not lines[0].lower().startswith("%%matrixmarket"):
        raise InputFileError(f"{p}: not a valid Matrix Market file (no %%MatrixMarket header)")
    head = lines[0].lower().split()
    if len(head) != 5 or head[1] != "matrix" or head[2] not in ("coordinate", "array"):
        raise InputFileError(f"{p}: Matrix Market header {lines[0][:80]!r}: expected "
                             f"'%%MatrixMarket matrix coordinate|array real general|symmetric'")
    if head[3] not in _MM_FIELDS:
        raise InputFileError(f"{p}: Matrix Market field {head[3]!r}; expected real or integer")
    if head[4] not in _MM_SYMMETRY:
        raise InputFileError(f"{p}: Matrix Market symmetry {head[4]!r}; valid: "
                             f"{', '.join(_MM_SYMMETRY)}")
    body = [ln.split() for ln in lines[1:] if ln.strip() and not ln.lstrip().startswith("%")]
    if not body:
        raise InputFileError(f"{p}: Matrix Market file has no size line")
    coord = head[2] == "coordinate"
    size = body[0]
    if len(size) != (3 if coord else 2):
        raise InputFileError(f"{p}: Matrix Market size line {' '.join(size)!r}: expected "
                             f"{'rows columns entries' if coord else 'rows columns'}")
    nrow, ncol = (parse_int(t, p, "matrix size") for t in size[:2])
    check_order(p, nrow, ncol)
    sym = head[4]
    if sym != "general" and nrow != ncol:
        raise InputFileError(f"{p}: a {sym} matrix must be square, not {nrow}x{ncol}")
    a = np.zeros((nrow, ncol))
    data = body[1:]
    if coord:
        nnz = parse_int(size[2], p, "entry count")
        if len(data) != nnz:
            raise InputFileError(f"{p}: Matrix Market header says {nnz} entries, the file "
                                 f"has {len(data)}")
        for k, row in enumerate(data):
            if len(row) != 3:
                raise InputFileError(f"{p}: entry {k + 1} {' '.join(row)!r}: expected "
                                     f"'row column value'")
            i, j = (parse_int(t, p, "index") for t in row[:2])
            if not (1 <= i <= nrow and 1 <= j <= ncol):
                raise InputFileError(f"{p}: entry {k + 1} at ({i}, {j}) is outside the "
                                     f"{nrow}x{ncol} matrix")
            a[i - 1, j - 1] += parse_float(row[2], p, "value")
    else:
        vals = [t for row in data for t in row]
        n_expected = nrow * ncol if sym == "general" else (
            nrow * (nrow + 1) // 2 if sym == "symmetric" else nrow * (nrow - 1) // 2)
        if len(vals) != n_expected:
            raise InputFileError(f"{p}: Matrix Market array has {len(vals)} values; expected "
                                 f"{n_expected}")
        it = iter(parse_float(t, p, "value") for t in vals)
        for j in range(ncol):  # column-major, lower triangle for (skew-)symmetric
            start = 0 if sym == "general" else (j if sym == "symmetric" else j + 1)
            for i in range(start, nrow):
                a[i, j] = next(it)
    if sym == "symmetric":  # one triangle stored (the lower one by the standard)
        a = a + a.T - np.diag(np.diag(a))
    elif sym == "skew-symmetric":
        a = a - a.T
    return a
