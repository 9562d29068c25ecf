"""Matrix files: readers of a super-element's K and M, and the writer.

A super-element replaces a link's beam element by matrices exported from a finite-element
code after reduction onto the link's two end nodes. DOFs: ``[ux uy uz rx ry rz]`` of end 1
then end 2, in the link frame, SI units (N/m, N, N m; kg, kg m, kg m^2). The physics checks
(size, symmetry, definiteness, rigid-body modes) are in
:mod:`pinflex.core.elements.superelement`.

Readers (:func:`read_matrix`, by suffix), one module per format:

- ``.mtx`` Matrix Market (general or symmetric storage), :mod:`pinflex.io.matrix_market`;
- ``.rb``, ``.hb``, ``.rsa``, ``.rua`` Harwell-Boeing, assembled real matrices ``RUA``
  and ``RSA``, :mod:`pinflex.io.harwell_boeing`;
- ``.pch``, ``.dmig`` Nastran DMIG punch (small, large or free field), real matrices of
  form 1, 2 or 6; one file may hold several matrices (``KAAX`` and ``MAAX``, ``KAA`` and
  ``MAA``), chosen by ``name``; DOF order: see :mod:`pinflex.io.dmig`;
- ``.npz`` with arrays ``K`` and ``M`` (``allow_pickle=False``), chosen by ``name``, here.

Writer: :func:`write_superelement` (``.npz``, a ``.mtx`` pair, DMIG ``.pch``).
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse
from numpy.typing import ArrayLike, NDArray

from pinflex.errors import ConfigError, InputFileError, ModelError
from pinflex.io.dmig import dmig_lines, parse_dmig, read_dmig
from pinflex.io.harwell_boeing import read_harwell_boeing
from pinflex.io.matrix_market import read_matrix_market
from pinflex.io.numbers import MAX_ORDER as MAX_ORDER  # importable here, as before
from pinflex.io.numbers import check_order, one_line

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


def _sym(a: FloatArray) -> FloatArray:
    return 0.5 * (a + a.T) if a.ndim == 2 and a.shape[0] == a.shape[1] else a


# --------------------------------------------------------------------------- dispatch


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
            check_order(p, int(arr.shape[0]), int(arr.shape[1]))
            return np.asarray(arr, dtype=float)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {exc}") from None
    except (ValueError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise InputFileError(f"{p}: not a valid npz file ({one_line(exc)})") from None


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
        return read_matrix_market(p)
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
            raise InputFileError(f"{p}: not a valid npz file ({one_line(exc)})") from None
    if suffix in _DMIG_SUFFIXES:
        return list(parse_dmig(p))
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
        lines += dmig_lines("KAAX", k) + dmig_lines("MAAX", m)
        p.write_text("\n".join(lines) + "\n", encoding="ascii")
        return p.name
    raise InputFileError(f"{p}: unknown super-element format {p.suffix!r}; use .npz, .mtx or .pch")
