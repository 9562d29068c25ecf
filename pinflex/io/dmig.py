"""Nastran DMIG matrix files: bulk-data cards, the reader and the writing helpers.

``.pch``, ``.dmig``: DMIG punch, small field, large field (``DMIG*``, ``*`` continuations) or
free field (commas), real matrices of form 1, 2 or 6 (symmetric, one triangle stored); one
file may hold several matrices (``KAAX`` and ``MAAX``, ``KAA`` and ``MAA``), chosen by
``name``.

DMIG DOF order: every grid point that appears with a component 1-6 contributes its six DOFs
``1..6`` (absent components are zero rows), grids sorted by ascending id (or in the order
given by ``grid_order``), then scalar points (component 0) by ascending id. For a link, the
grid with the smaller id is therefore end 1 unless ``grid_order`` says otherwise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError
from pinflex.io.numbers import check_order, parse_float, parse_int, read_lines

__all__ = ["dmig_lines", "parse_dmig", "read_dmig"]

FloatArray = NDArray[np.float64]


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


def parse_dmig(p: Path) -> dict[str, _DmigMatrix]:
    """Every DMIG matrix of a file, by upper-case name, as read (entries by DOF pair)."""
    matrices: dict[str, _DmigMatrix] = {}
    for card, f, line_no in _logical_cards(read_lines(p)):
        if card != "DMIG":
            continue
        where = f"line {line_no}"
        name = f[0].upper()
        if not name:
            raise InputFileError(f"{p}: {where}: DMIG card without a matrix name")
        if f[1] == "0":
            form = parse_int(f[2], p, f"{where}: DMIG {name} form")
            tin = parse_int(f[3], p, f"{where}: DMIG {name} TIN")
            if tin not in (1, 2):
                raise InputFileError(
                    f"{p}: {where}: DMIG {name} has TIN = {tin}; only real matrices (1, 2)"
                )
            if form not in (1, 2, 6, 9):
                raise InputFileError(f"{p}: {where}: DMIG {name} form {form} not supported")
            ncol = parse_int(f[7], p, f"{where}: DMIG {name} NCOL") if f[7:8] and f[7] else 0
            matrices[name] = _DmigMatrix(name, form, ncol, {})
            continue
        if name not in matrices:
            raise InputFileError(f"{p}: {where}: DMIG {name} column before its header card")
        col = (parse_int(f[1], p, f"{where}: GJ"), parse_int(f[2] or "0", p, f"{where}: CJ"))
        terms = f[4:]
        for j in range(0, len(terms) - 2, 4):
            g, c, a = terms[j : j + 3]
            if not g:
                continue
            row = (parse_int(g, p, f"{where}: G"), parse_int(c or "0", p, f"{where}: C"))
            value = parse_float(a or "0", p, f"{where}: DMIG {name} value")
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
    matrices = parse_dmig(p)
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
    check_order(p, len(index), len(index))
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


# --------------------------------------------------------------------------- writing


def _dmig_field(value: float | int | str) -> str:
    if isinstance(value, float):
        return f"{value:16.9E}"
    return f"{value!s:>16}"


def dmig_lines(name: str, a: FloatArray) -> list[str]:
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
