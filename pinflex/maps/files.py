"""The map file format: header, columns and records of the CSV / npz a map writes; reading.

A map file starts with a header (``# pinflex-map-1 {json}`` on the first line of a CSV, a
``header`` array in an npz) carrying a hash of the map's arguments and describing the map
(axes and their values, units, the pose of the joints off the grid, the analysis options:
files of pinflex 0.1.0 have only ``axes`` as [start, stop, count]). The CSV has one row per
pose (:func:`columns`); the npz holds the grid-shaped arrays (:meth:`MapArrays.live`), a
``done`` mask and the ``reason`` of each pose. :class:`MapArrays` are the per-pose arrays
both fill. Writing and resuming: :mod:`pinflex.maps.store`; reading a whole map back:
:func:`pinflex.read_map`.
"""

from __future__ import annotations

import csv
import io
import json
import math
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError, PinflexError

FORMAT = "pinflex-map-1"

DAMAGED_ZIP = (ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error, NotImplementedError)
"""What reading a damaged npz member raises (NotImplementedError: a compression method byte
changed; zlib.error: bad compressed data; the rest: cut, wrong CRC, not an array)."""

FloatArray = NDArray[np.float64]


def columns(axes: Sequence[str], n: int, estimates: bool = True) -> list[str]:
    """The columns of a CSV map over ``axes`` with ``n`` modes, in file order.

    ``estimates``: with the ``error{k}`` columns (each frequency's error bound); files
    written before maps kept them do not have these, and still resume and read.
    """
    return ([f"i_{a}" for a in axes] + list(axes) + [f"f{k + 1}_hz" for k in range(n)]
            + [f"tracked{k + 1}_hz" for k in range(n)]
            + ([f"error{k + 1}" for k in range(n)] if estimates else [])
            + ["mac_min", "mechanisms", "stiffness", "status", "reason"])


def csv_layout(names: Sequence[str] | None, axes: Sequence[str], n: int) -> bool | None:
    """Whether CSV columns ``names`` carry the error estimates; None if not a map's columns."""
    if names is None:
        return None
    for estimates in (True, False):
        if list(names) == columns(axes, n, estimates):
            return estimates
    return None


# ----------------------------------------------------------------------------- arrays


@dataclass
class MapArrays:
    """The per-pose arrays of a map, grid-shaped (``shape``), filled as poses come in.

    Attributes:
        freq: shape + (n,) sorted frequencies [Hz] (NaN: not analysed).
        tracked: shape + (n,) tracked frequencies [Hz].
        bound: shape + (n,) the error estimate of each sorted frequency (NaN: not
            analysed, or not in the file read).
        mac: shape, smallest MAC of the tracking.
        mech: shape, zero-stiffness motions (-1: failed).
        stiff: shape, the stiffness entry, or None when no stiffness is mapped.
        ok: shape, True where analysed.
        done: shape, True where the pose is in (computed or read back).
        errors: flat index -> reason.

    """

    freq: FloatArray
    tracked: FloatArray
    bound: FloatArray
    mac: FloatArray
    mech: NDArray[np.int64]
    stiff: FloatArray | None
    ok: NDArray[np.bool_]
    done: NDArray[np.bool_]
    errors: dict[int, str]

    @classmethod
    def empty(cls, shape: tuple[int, ...], n: int, stiffness: bool) -> MapArrays:
        """Arrays of a map where nothing is computed yet."""
        return cls(np.full(shape + (n,), np.nan), np.full(shape + (n,), np.nan),
                   np.full(shape + (n,), np.nan), np.full(shape, np.nan),
                   np.full(shape, -1, dtype=np.int64),
                   np.full(shape, np.nan) if stiffness else None,
                   np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool), {})

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape."""
        return self.ok.shape

    def live(self) -> dict[str, Any]:
        """The arrays an npz map holds, by their name in the file (live references)."""
        return {"frequencies_hz": self.freq, "tracked_hz": self.tracked,
                "error_estimate": self.bound, "mac_min": self.mac,
                "mechanisms": self.mech, "stiffness": self.stiff, "ok": self.ok}

    def put_row(self, flat: int, r: dict[str, Any]) -> None:
        """Store a record read from a file (see :meth:`record`; no ``error{k}``: NaN)."""
        idx = np.unravel_index(flat, self.shape)
        n = self.freq.shape[-1]
        self.done[idx] = True
        self.freq[idx] = [_float(r[f"f{k + 1}_hz"]) for k in range(n)]
        self.tracked[idx] = [_float(r[f"tracked{k + 1}_hz"]) for k in range(n)]
        self.bound[idx] = [_float(r.get(f"error{k + 1}")) for k in range(n)]
        self.mac[idx] = _float(r["mac_min"])
        self.mech[idx] = int(float(r["mechanisms"]))
        if self.stiff is not None:
            self.stiff[idx] = _float(r["stiffness"])
        self.ok[idx] = r["status"] == "ok"
        if r["reason"]:
            self.errors[flat] = str(r["reason"])

    def put_rows(self, path: Path, rows: dict[int, dict[str, Any]]) -> None:
        """Store the records read from a file; a record that is not numbers is an error."""
        for flat, r in rows.items():
            try:
                self.put_row(flat, r)
            except (ValueError, TypeError, KeyError, OverflowError):  # "x", "inf" mechanisms
                where = ", ".join(f"{k}={v}" for k, v in r.items() if k.startswith("i_"))
                raise InputFileError(f"{path}: the pose at {where or flat} is damaged: "
                                     f"delete the file and rerun") from None

    def record(self, flat: int, axes: Sequence[str], values: Sequence[FloatArray]
               ) -> dict[str, Any]:
        """The record of one pose as a file stores it (the CSV columns)."""
        idx = tuple(int(i) for i in np.unravel_index(flat, self.shape))
        n = self.freq.shape[-1]
        rec: dict[str, Any] = {f"i_{a}": i for a, i in zip(axes, idx, strict=True)}
        rec.update({a: float(v[i]) for a, v, i in zip(axes, values, idx, strict=True)})
        rec.update({f"f{k + 1}_hz": float(self.freq[idx][k]) for k in range(n)})
        rec.update({f"tracked{k + 1}_hz": float(self.tracked[idx][k]) for k in range(n)})
        rec.update({f"error{k + 1}": float(self.bound[idx][k]) for k in range(n)})
        rec.update(mac_min=float(self.mac[idx]), mechanisms=int(self.mech[idx]),
                   stiffness=float(self.stiff[idx]) if self.stiff is not None else math.nan,
                   status="ok" if self.ok[idx] else "failed",
                   reason=self.errors.get(flat, ""))
        return rec


# ----------------------------------------------------------------------------- reading


def not_a_map(path: Path) -> PinflexError:
    """The error for an existing file that is not a pinflex map."""
    return InputFileError(f"{path}: exists and is not a pinflex map file: choose another "
                          f"output file or delete it")


def read_csv(path: Path) -> tuple[dict[str, Any], list[str] | None, list[dict[str, str]], bool]:
    """Read a CSV map without changing it.

    Returns:
        (header, column names, rows, cut): ``cut`` when the last row was incomplete (a map
        killed while writing it) and left out.

    Raises:
        InputFileError: unreadable, or not a pinflex map file.

    """
    try:
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
    except UnicodeDecodeError:
        raise not_a_map(path) from None
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    first, _, rest = text.partition("\n")
    header = parse_header(first)
    if header is None:
        raise not_a_map(path)
    cut = not text.endswith("\n")
    if cut:
        rest = rest[: rest.rfind("\n") + 1]
    try:
        reader = csv.DictReader(io.StringIO(rest))
        rows = list(reader)
        names = None if reader.fieldnames is None else list(reader.fieldnames)
        return header, names, rows, cut
    except csv.Error:
        raise InputFileError(f"{path}: the rows are damaged: delete the file and rerun") from None


def read_npz(path: Path) -> tuple[dict[str, Any], dict[str, NDArray[Any]]]:
    """Read an npz map: (header, every array in memory).

    Raises:
        InputFileError: unreadable, damaged, or not a pinflex map file.

    """
    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError):
        # a pickle, text, a cut or damaged zip
        raise not_a_map(path) from None
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not isinstance(z, np.lib.npyio.NpzFile):  # a plain .npy
        raise not_a_map(path)
    with z:
        try:
            if "header" not in z.files:
                raise not_a_map(path)
            arrays = {k: z[k] for k in z.files}
        except DAMAGED_ZIP:  # a damaged member
            raise InputFileError(f"{path}: the file is damaged: delete it and rerun the "
                                 f"map") from None
    header = _json_object(str(arrays.pop("header")))
    if header is None:
        raise not_a_map(path)
    return header, arrays


def parse_header(line: str) -> dict[str, Any] | None:
    """The header of the first line of a CSV map, or None when it is not one."""
    prefix = f"# {FORMAT} "
    return _json_object(line[len(prefix):]) if line.startswith(prefix) else None


def _json_object(text: str) -> dict[str, Any] | None:
    try:
        h = json.loads(text)
    except ValueError:
        return None
    return h if isinstance(h, dict) and isinstance(h.get("hash"), str) else None


def row_index(path: Path, r: dict[str, str], axes: Sequence[str], shape: tuple[int, ...],
              line: int) -> int:
    """The flat grid index of a CSV row, or an error naming the row."""
    try:
        idx = tuple(int(r[f"i_{a}"]) for a in axes)
        return int(np.ravel_multi_index(idx, shape))
    except (ValueError, TypeError, KeyError):
        raise InputFileError(f"{path}: row {line} is damaged: delete the file and "
                             f"rerun") from None


# ----------------------------------------------------------------------------- cells


def header_line(header: dict[str, Any]) -> str:
    """The first line of a CSV map."""
    return f"# {FORMAT} " + json.dumps(header, separators=(",", ":"), default=str)


def cell(v: Any) -> str:
    """A value as a CSV cell: floats exactly (repr), NaN as empty."""
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "" if math.isnan(f) else repr(f)  # inf stays "inf": read back as inf
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def _float(v: Any) -> float:
    if v is None or v == "":
        return math.nan
    return float(v)
