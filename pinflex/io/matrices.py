"""Matrix files: readers of a super-element's K and M, and the writer.

A super-element replaces a link's beam element by matrices exported from a finite-element
code after reduction onto the link's two end nodes. DOFs: ``[ux uy uz rx ry rz]`` of end 1
then end 2, in the link frame, SI units (N/m, N, N m; kg, kg m, kg m^2). The physics checks
(size, symmetry, definiteness, rigid-body modes) are in
:mod:`pinflex.core.elements.superelement`.

Readers (:func:`read_matrix`, by suffix):

- ``.mtx`` Matrix Market (``scipy.io.mmread``; general or symmetric storage);
- ``.rb``, ``.hb``, ``.rsa``, ``.rua`` Harwell-Boeing, assembled real matrices ``RUA``
  (unsymmetric) and ``RSA`` (symmetric, one triangle stored, as written by Ansys ``HBMAT``),
  read by a small reader of our own that parses the Fortran formats of the header, e.g.
  ``(16I5)``, ``(4E20.12)``, ``(1P,3D25.16)`` (``scipy.io.hb_read`` refuses ``RSA``);
- ``.pch``, ``.dmig`` Nastran DMIG punch, small field, large field (``DMIG*``, ``*``
  continuations) or free field (commas), real matrices of form 1, 2 or 6 (symmetric, one
  triangle stored); one file may hold several matrices (``KAAX`` and ``MAAX``, ``KAA`` and
  ``MAA``), chosen by ``name``;
- ``.npz`` with arrays ``K`` and ``M`` (``allow_pickle=False``), chosen by ``name``.

DMIG DOF order: every grid point that appears with a component 1-6 contributes its six DOFs
``1..6`` (absent components are zero rows), grids sorted by ascending id (or in the order
given by ``grid_order``), then scalar points (component 0) by ascending id. For a link, the
grid with the smaller id is therefore end 1 unless ``grid_order`` says otherwise.

Writer: :func:`write_superelement` (``.npz``, a ``.mtx`` pair, DMIG ``.pch``).
"""

from __future__ import annotations

import re
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from pinflex.errors import ConfigError, InputFileError, ModelError

__all__ = [
    "K_NAMES",
    "M_NAMES",
    "load_superelement",
    "read_dmig",
    "read_harwell_boeing",
    "read_matrix",
    "write_superelement",
]

FloatArray = NDArray[np.float64]

#: Matrix names tried, in order, for the stiffness and mass in a DMIG or npz file.
K_NAMES: tuple[str, ...] = ("KAAX", "KAA", "KGG", "K")
M_NAMES: tuple[str, ...] = ("MAAX", "MAA", "MGG", "M")

_HB_SUFFIXES = (".rb", ".hb", ".rsa", ".rua")
_DMIG_SUFFIXES = (".pch", ".dmig")

#: Largest matrix order read (a super-element is 12 + its internal modes): 4000 x 4000
#: doubles are 128 MB, dense.
MAX_ORDER = 4000


def _check_order(p: Path, nrow: int, ncol: int) -> None:
    if not (1 <= nrow <= MAX_ORDER and 1 <= ncol <= MAX_ORDER):
        raise InputFileError(f"{p}: a {nrow}x{ncol} matrix; a super-element matrix has "
                             f"1 to {MAX_ORDER} rows and columns")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:200] or type(exc).__name__


def _sym(a: FloatArray) -> FloatArray:
    return 0.5 * (a + a.T) if a.ndim == 2 and a.shape[0] == a.shape[1] else a


# --------------------------------------------------------------------------- numbers


_IMPLICIT_EXPONENT = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+))([+-]\d+)$")


def _parse_float(text: str, path: Path, what: str) -> float:
    """Parse a Fortran or Nastran real: ``1.5E+3``, ``1.5D+3``, ``1.5+3``, ``.5-2``."""
    s = text.strip().upper().replace("D", "E")
    match = _IMPLICIT_EXPONENT.match(s)
    if match:
        s = f"{match.group(1)}E{match.group(2)}"
    try:
        return float(s)
    except ValueError:
        raise InputFileError(f"{path}: {what}: {text.strip()!r} is not a number") from None


def _parse_int(text: str, path: Path, what: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise InputFileError(f"{path}: {what}: {text.strip()!r} is not an integer") from None


# --------------------------------------------------------------------------- Harwell-Boeing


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
    lines = _read_lines(p)
    if len(lines) < 4:
        raise InputFileError(f"{p}: Harwell-Boeing header is shorter than 4 lines")
    counts = lines[1].split()
    if len(counts) < 4:
        raise InputFileError(f"{p}: Harwell-Boeing line 2 needs the four card counts")
    ptrcrd, indcrd, valcrd = (_parse_int(c, p, "card count") for c in counts[1:4])
    rhscrd = _parse_int(counts[4], p, "card count") if len(counts) > 4 else 0
    mxtype = lines[2][:3].strip().upper()
    dims = lines[2][3:].split()
    if len(dims) < 3:
        raise InputFileError(f"{p}: Harwell-Boeing line 3 needs NROW NCOL NNZERO")
    nrow, ncol, nnz = (_parse_int(d, p, "matrix size") for d in dims[:3])
    _check_order(p, nrow, ncol)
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
    ptr = [_parse_int(f, p, "pointer") for f in _fixed_fields(blocks[0], ptr_fmt, ncol + 1)]
    ind = [_parse_int(f, p, "row index") for f in _fixed_fields(blocks[1], ind_fmt, nnz)]
    val_fields = _fixed_fields(blocks[2], val_fmt, nnz, real=True)
    val = [_parse_float(f, p, "value") for f in val_fields]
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


# --------------------------------------------------------------------------- DMIG


def _card_fields(line: str) -> tuple[str, list[str]]:
    """Split one physical bulk-data line into its field 1 and its data fields.

    Small field gives 8 data fields, large field 4; free field (commas) as many as given
    (a trailing continuation marker ``+x``/``*x`` dropped), padded to a multiple of 8 (4 when
    large), so a long free-field line reads as if continued. Field 10 (continuation marker)
    of fixed-format lines is dropped.
    """
    if "," in line:
        tokens = [t.strip() for t in line.split(",")]
        head = tokens[0]
        large = head.endswith("*") or head.startswith("*")
        size = 4 if large else 8
        data = tokens[1:]
        if data and data[-1][:1] in ("+", "*"):
            data = data[:-1]
        data = data + [""] * (-len(data) % size)
        return head, data
    head = line[0:8].strip()
    large = head.endswith("*") or head.startswith("*")
    if large:
        return head, [line[8 + 16 * j : 24 + 16 * j].strip() for j in range(4)]
    return head, [line[8 + 8 * j : 16 + 8 * j].strip() for j in range(8)]


def _logical_cards(lines: Sequence[str]) -> list[tuple[str, list[str], int]]:
    """Group physical lines into logical cards ``(name, data fields, first line number)``."""
    cards: list[tuple[str, list[str], int]] = []
    for number, raw in enumerate(lines, start=1):
        line = raw.rstrip("\n").expandtabs(8)
        if not line.strip() or line.lstrip().startswith("$"):
            continue
        head, data = _card_fields(line)
        is_cont = head == "" or head[0] in "+*"
        if is_cont:
            if cards:
                cards[-1][1].extend(data)
            continue
        name = head.rstrip("*").upper()
        if name == "ENDDATA":
            break
        cards.append((name, data, number))
    return cards


@dataclass
class _DmigMatrix:
    name: str
    form: int
    ncol: int
    entries: dict[tuple[tuple[int, int], tuple[int, int]], float]


def _parse_dmig(p: Path) -> dict[str, _DmigMatrix]:
    matrices: dict[str, _DmigMatrix] = {}
    for card, f, line_no in _logical_cards(_read_lines(p)):
        if card != "DMIG":
            continue
        where = f"line {line_no}"
        name = f[0].upper()
        if not name:
            raise InputFileError(f"{p}: {where}: DMIG card without a matrix name")
        if f[1] == "0":
            form = _parse_int(f[2], p, f"{where}: DMIG {name} form")
            tin = _parse_int(f[3], p, f"{where}: DMIG {name} TIN")
            if tin not in (1, 2):
                raise InputFileError(
                    f"{p}: {where}: DMIG {name} has TIN = {tin}; only real matrices (1, 2)"
                )
            if form not in (1, 2, 6, 9):
                raise InputFileError(f"{p}: {where}: DMIG {name} form {form} not supported")
            ncol = _parse_int(f[7], p, f"{where}: DMIG {name} NCOL") if f[7:8] and f[7] else 0
            matrices[name] = _DmigMatrix(name, form, ncol, {})
            continue
        if name not in matrices:
            raise InputFileError(f"{p}: {where}: DMIG {name} column before its header card")
        col = (_parse_int(f[1], p, f"{where}: GJ"), _parse_int(f[2] or "0", p, f"{where}: CJ"))
        terms = f[4:]
        for j in range(0, len(terms) - 2, 4):
            g, c, a = terms[j : j + 3]
            if not g:
                continue
            row = (_parse_int(g, p, f"{where}: G"), _parse_int(c or "0", p, f"{where}: C"))
            value = _parse_float(a or "0", p, f"{where}: DMIG {name} value")
            matrices[name].entries[(row, col)] = value
    return matrices


def _dmig_dofs(
    m: _DmigMatrix, p: Path, grid_order: Sequence[int] | None
) -> dict[tuple[int, int], int]:
    keys = {k for pair in m.entries for k in pair}
    bad = [k for k in keys if not 0 <= k[1] <= 6]
    if bad:
        raise InputFileError(f"{p}: DMIG {m.name}: component {bad[0][1]} of grid {bad[0][0]}")
    grids = sorted({g for g, c in keys if c > 0})
    scalars = sorted({g for g, c in keys if c == 0})
    if grid_order is not None:
        order = [int(g) for g in grid_order]
        missing = [g for g in grids if g not in order]
        if missing:
            raise InputFileError(
                f"{p}: DMIG {m.name}: grid {missing[0]} is not in grid_order {order}"
            )
        grids = order
    index: dict[tuple[int, int], int] = {}
    for g in grids:
        for c in range(1, 7):
            index[(g, c)] = len(index)
    for g in scalars:
        index[(g, 0)] = len(index)
    return index


def read_dmig(
    path: str | Path, name: str | None = None, grid_order: Sequence[int] | None = None
) -> FloatArray:
    """Read one real matrix from a Nastran DMIG punch/bulk file.

    Header card ``DMIG NAME 0 FORM TIN TOUT POLAR - NCOL``; column cards
    ``DMIG NAME GJ CJ - G1 C1 A1 - G2 C2 A2 - ...`` (``B`` fields blank for real matrices).
    Form 6 (symmetric) stores one triangle; the full matrix is returned. DOF order: see the
    module docstring.

    Args:
        path: File to read.
        name: Matrix name (case-insensitive); optional when the file holds one matrix.
        grid_order: Grid ids in the wanted order (default ascending).

    Returns:
        (n, n) dense matrix (n = 6 * grids + scalar points), or (n, m) for form 9/2.

    Raises:
        InputFileError: Malformed card, unknown or ambiguous name.

    """
    p = Path(path)
    matrices = _parse_dmig(p)
    if not matrices:
        raise InputFileError(f"{p}: no DMIG matrix found")
    if name is None:
        if len(matrices) > 1:
            raise InputFileError(
                f"{p}: holds DMIG matrices {', '.join(matrices)}; choose one with name="
            )
        m = next(iter(matrices.values()))
    else:
        if name.upper() not in matrices:
            raise InputFileError(
                f"{p}: no DMIG matrix {name!r}; the file holds {', '.join(matrices)}"
            )
        m = matrices[name.upper()]
    index = _dmig_dofs(m, p, grid_order)
    _check_order(p, len(index), len(index))
    a = np.zeros((len(index), len(index)))
    filled = np.zeros(a.shape, dtype=bool)
    for (row, col), value in m.entries.items():
        i, j = index[row], index[col]
        a[i, j] = value
        filled[i, j] = True
    if m.form == 6:
        both = filled & filled.T & ~np.eye(a.shape[0], dtype=bool)
        if np.any(both & (np.abs(a - a.T) > 1e-12 * np.max(np.abs(a)))):
            raise InputFileError(
                f"{p}: symmetric DMIG {m.name} gives both (i, j) and (j, i) with different values"
            )
        lower = np.where(filled, a, a.T)
        a = np.where(filled | filled.T, lower, 0.0)
    return a


# --------------------------------------------------------------------------- dispatch


def _read_lines(p: Path) -> list[str]:
    try:
        return p.read_text(encoding="latin-1").splitlines()
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {exc.strerror or exc}") from None


_MM_FIELDS = ("real", "integer", "double")
_MM_SYMMETRY = ("general", "symmetric", "skew-symmetric")


def _read_mtx(p: Path) -> FloatArray:
    """A real Matrix Market file (coordinate or array; general, symmetric, skew-symmetric).

    Read by a small reader of our own: scipy's C++ reader crashes the interpreter on some
    damaged files (seen with scipy 1.17 on a mutated header), a crash no caller can catch.
    """
    lines = _read_lines(p)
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
    nrow, ncol = (_parse_int(t, p, "matrix size") for t in size[:2])
    _check_order(p, nrow, ncol)
    sym = head[4]
    if sym != "general" and nrow != ncol:
        raise InputFileError(f"{p}: a {sym} matrix must be square, not {nrow}x{ncol}")
    a = np.zeros((nrow, ncol))
    data = body[1:]
    if coord:
        nnz = _parse_int(size[2], p, "entry count")
        if len(data) != nnz:
            raise InputFileError(f"{p}: Matrix Market header says {nnz} entries, the file "
                                 f"has {len(data)}")
        for k, row in enumerate(data):
            if len(row) != 3:
                raise InputFileError(f"{p}: entry {k + 1} {' '.join(row)!r}: expected "
                                     f"'row column value'")
            i, j = (_parse_int(t, p, "index") for t in row[:2])
            if not (1 <= i <= nrow and 1 <= j <= ncol):
                raise InputFileError(f"{p}: entry {k + 1} at ({i}, {j}) is outside the "
                                     f"{nrow}x{ncol} matrix")
            a[i - 1, j - 1] += _parse_float(row[2], p, "value")
    else:
        vals = [t for row in data for t in row]
        n_expected = nrow * ncol if sym == "general" else (
            nrow * (nrow + 1) // 2 if sym == "symmetric" else nrow * (nrow - 1) // 2)
        if len(vals) != n_expected:
            raise InputFileError(f"{p}: Matrix Market array has {len(vals)} values; expected "
                                 f"{n_expected}")
        it = iter(_parse_float(t, p, "value") for t in vals)
        for j in range(ncol):  # column-major, lower triangle for (skew-)symmetric
            start = 0 if sym == "general" else (j if sym == "symmetric" else j + 1)
            for i in range(start, nrow):
                a[i, j] = next(it)
    if sym == "symmetric":  # one triangle stored (the lower one by the standard)
        a = a + a.T - np.diag(np.diag(a))
    elif sym == "skew-symmetric":
        a = a - a.T
    return a


def _read_npz(p: Path, name: str | None) -> FloatArray:
    try:
        with np.load(p, allow_pickle=False) as data:
            names = list(data.files)
            if name is None:
                if len(names) != 1:
                    raise InputFileError(
                        f"{p}: holds arrays {', '.join(names)}; choose one with name="
                    )
                key = names[0]
            elif name in names:
                key = name
            else:
                raise InputFileError(f"{p}: no array {name!r}; the file holds {', '.join(names)}")
            arr = data[key]
            if arr.ndim != 2 or arr.dtype.kind not in "biuf":
                raise InputFileError(f"{p}: array {key!r} is a {arr.dtype} array of shape "
                                     f"{arr.shape}; expected a real matrix")
            _check_order(p, int(arr.shape[0]), int(arr.shape[1]))
            return np.asarray(arr, dtype=float)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {exc}") from None
    except (ValueError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise InputFileError(f"{p}: not a valid npz file ({_one_line(exc)})") from None


def read_matrix(
    path: str | Path, name: str | None = None, grid_order: Sequence[int] | None = None
) -> FloatArray:
    """Read a dense real matrix from a file, the format chosen by suffix.

    Args:
        path: ``.mtx``, ``.rb``/``.hb``/``.rsa``/``.rua``, ``.pch``/``.dmig`` or ``.npz``.
        name: Matrix (DMIG) or array (npz) name when the file holds several.
        grid_order: DMIG only: grid ids in the wanted order.

    Returns:
        The matrix, dense.

    Raises:
        InputFileError: Missing, unreadable or malformed file, unknown suffix.

    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"{p}: file not found")
    suffix = p.suffix.lower()
    if suffix == ".mtx":
        return _read_mtx(p)
    if suffix in _HB_SUFFIXES:
        return read_harwell_boeing(p)
    if suffix in _DMIG_SUFFIXES:
        return read_dmig(p, name=name, grid_order=grid_order)
    if suffix == ".npz":
        return _read_npz(p, name)
    raise InputFileError(
        f"{p}: unknown matrix format {p.suffix!r}; use .mtx, .rb/.hb (Harwell-Boeing), "
        ".pch (Nastran DMIG) or .npz"
    )


def _pick_name(p: Path, available: Sequence[str], candidates: Sequence[str], what: str) -> str:
    upper = {a.upper(): a for a in available}
    for c in candidates:
        if c.upper() in upper:
            return upper[c.upper()]
    raise InputFileError(
        f"{p}: no {what} matrix (tried {', '.join(candidates)}); the file holds "
        f"{', '.join(available)}"
    )


def _file_names(p: Path) -> list[str]:
    suffix = p.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(p, allow_pickle=False) as data:
                return list(data.files)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise InputFileError(f"{p}: not a valid npz file ({_one_line(exc)})") from None
    if suffix in _DMIG_SUFFIXES:
        return list(_parse_dmig(p))
    return []


def _read_named(
    p: Path, candidates: Sequence[str], what: str, name: str | None, single_ok: bool
) -> FloatArray:
    """Read the matrix ``name``, else the first of ``candidates`` the file holds.

    With ``single_ok``, a file holding a single matrix is read whatever its name.
    """
    if not p.is_file():
        raise InputFileError(f"{p}: file not found")
    names = _file_names(p)
    if name is None and names and not (single_ok and len(names) == 1):
        name = _pick_name(p, names, candidates, what)
    return read_matrix(p, name=name)


def load_superelement(
    spec: str | Path | Mapping[str, str], base_dir: str | Path = "."
) -> tuple[FloatArray, FloatArray]:
    """Load a super-element's stiffness and mass matrices.

    Args:
        spec: A path to one file holding both matrices (``.npz`` with arrays ``K`` and ``M``,
            or a DMIG ``.pch`` with e.g. ``KAAX`` and ``MAAX``, see :data:`K_NAMES` and
            :data:`M_NAMES`), or a mapping ``{"K": path, "M": path}`` with optional
            ``"K_name"``/``"M_name"`` for files holding several matrices.
        base_dir: Directory relative paths are resolved against.

    Returns:
        ``(K, M)``, dense, as read (not validated: see :func:`check_superelement`).

    Raises:
        ConfigError: The spec is neither a path nor a mapping with keys K and M.
        InputFileError: A file is missing or malformed.

    """
    base = Path(base_dir)
    if isinstance(spec, (str, Path)):
        p = base / Path(spec)
        if p.suffix.lower() not in (".npz", *_DMIG_SUFFIXES):
            raise InputFileError(
                f"{p}: a single super-element file must be .npz or .pch (holding K and M); "
                "otherwise give {'K': path, 'M': path}"
            )
        k = _read_named(p, K_NAMES, "stiffness", None, single_ok=False)
        return k, _read_named(p, M_NAMES, "mass", None, single_ok=False)
    if isinstance(spec, Mapping):
        unknown = sorted(set(spec) - {"K", "M", "K_name", "M_name"})
        if unknown or "K" not in spec or "M" not in spec:
            raise ConfigError(
                f"super-element spec {dict(spec)!r}: expected keys K and M "
                "(and optionally K_name, M_name)"
            )
        k = _read_named(base / Path(spec["K"]), K_NAMES, "stiffness", spec.get("K_name"), True)
        m = _read_named(base / Path(spec["M"]), M_NAMES, "mass", spec.get("M_name"), True)
        return k, m
    raise ConfigError(
        f"super-element spec {spec!r}: expected a file path or a mapping with keys K and M"
    )


# --------------------------------------------------------------------------- writing


def _dmig_field(value: float | int | str) -> str:
    if isinstance(value, float):
        return f"{value:16.9E}"
    return f"{value!s:>16}"


def _dmig_lines(name: str, a: FloatArray) -> list[str]:
    """DMIG large-field cards of a symmetric matrix (form 6, upper triangle by columns)."""
    n = a.shape[0]
    n_grid = n // 6

    def dof(j: int) -> tuple[int, int]:
        if j < 6 * n_grid:
            return j // 6 + 1, j % 6 + 1
        return 1001 + j - 6 * n_grid, 0

    lines = [f"DMIG    {name:<8}{0:>8}{6:>8}{2:>8}{0:>8}{'':>8}{'':>8}{n:>8}"]
    for j in range(n):
        gj, cj = dof(j)
        rows = [i for i in range(j + 1) if a[i, j] != 0.0]
        if not rows:
            continue
        lines.append(f"DMIG*   {name:<16}{gj:>16}{cj:>16}{'':>16}")
        for i in rows:
            gi, ci = dof(i)
            lines.append(f"*       {gi:>16}{ci:>16}{_dmig_field(float(a[i, j]))}{'':>16}")
    return lines


def write_superelement(path: str | Path, K: ArrayLike, M: ArrayLike) -> str | dict[str, str]:
    """Write a super-element's stiffness and mass matrices.

    By suffix: ``.npz`` (arrays ``K`` and ``M``, exact); ``.mtx`` (two Matrix Market files
    ``<stem>_K.mtx`` and ``<stem>_M.mtx``, symmetric storage, 17 digits); ``.pch`` (Nastran
    DMIG punch, large field, symmetric form 6, matrices ``KAAX`` and ``MAAX``; the first
    ``6*g`` DOFs are grids ``1..g`` components 1-6, any remaining DOFs scalar points
    ``1001, 1002, ...``; 10 significant digits).

    Args:
        path: Output file; its suffix selects the format.
        K: (n, n) symmetric stiffness.
        M: (n, n) symmetric mass.

    Returns:
        The spec to pass to
        :func:`pinflex.core.elements.superelement.load_superelement`: the file name
        for ``.npz`` and ``.pch``, ``{"K": ..., "M": ...}`` file names for ``.mtx``, relative
        to the output directory.

    Raises:
        InputFileError: Unknown suffix.
        ModelError: Matrices not square or of different sizes.

    """
    p = Path(path)
    k = _sym(np.asarray(K, dtype=float))
    m = _sym(np.asarray(M, dtype=float))
    if k.ndim != 2 or k.shape[0] != k.shape[1] or k.shape != m.shape:
        raise ModelError(f"{p}: K {k.shape} and M {m.shape} must be square and of equal size")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        np.savez(p, K=k, M=m)
        return p.name
    if suffix == ".mtx":
        names = {"K": f"{p.stem}_K.mtx", "M": f"{p.stem}_M.mtx"}
        for key, a in (("K", k), ("M", m)):
            scipy.io.mmwrite(
                p.with_name(names[key]), scipy.sparse.coo_matrix(a), symmetry="symmetric",
                precision=17,
            )
        return names
    if suffix == ".pch":
        lines = ["$ pinflex super-element (DMIG, large field, symmetric form 6)"]
        lines += _dmig_lines("KAAX", k) + _dmig_lines("MAAX", m)
        p.write_text("\n".join(lines) + "\n", encoding="ascii")
        return p.name
    raise InputFileError(f"{p}: unknown super-element format {p.suffix!r}; use .npz, .mtx or .pch")
