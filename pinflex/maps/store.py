"""Map storage: writing a map file as poses are computed, and resuming from it.

A rerun with the same arguments reads back the poses already stored and refuses a file
written with other arguments (the header's hash, see :mod:`pinflex.maps.files`). The CSV
keeps the mode-tracking memory in ``FILE.track.npz`` next to it; the npz is rewritten
atomically. Errors writing the file are one line naming it.
"""

from __future__ import annotations

import contextlib
import csv
import json
import logging
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from pinflex.errors import ConfigError, InputFileError
from pinflex.maps.files import (
    DAMAGED_ZIP,
    MapArrays,
    cell,
    columns,
    csv_layout,
    header_line,
    not_a_map,
    read_csv,
    read_npz,
    row_index,
)
from pinflex.maps.tracking import ModeTracker

log = logging.getLogger(__name__)


@contextlib.contextmanager
def writing(path: Path) -> Iterator[None]:
    """Turn an OSError while writing ``path`` into one line naming it."""
    try:
        yield
    except OSError as exc:
        raise InputFileError(f"{path}: cannot write the map: "
                             f"{exc.strerror or type(exc).__name__}") from None


# ----------------------------------------------------------------------------- stores


class _Store:
    """A map file: rows written as computed, read back on a rerun."""

    def __init__(self, path: Path, header: dict[str, Any], arrays: MapArrays) -> None:
        self.path = path
        self.header = header
        self.arrays = arrays
        self.shape = arrays.shape
        self.estimates = True  # the file keeps the error estimates (not one written before)

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        """Rows already stored (flat index -> record) and the saved tracker memory."""
        raise NotImplementedError

    def open(self) -> None:
        """Get ready to append (after :meth:`load`)."""

    def append(self, flat: int, rec: dict[str, Any]) -> None:
        """Add one pose."""
        raise NotImplementedError

    def flush(self, tracker: ModeTracker | None, final: bool = False) -> None:
        """Make what was appended durable."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the file."""

    def _check(self, found: dict[str, Any]) -> None:
        h = str(found["hash"])
        if h != self.header["hash"]:
            raise InputFileError(
                f"{self.path}: was written by a map with other arguments (hash {h[:12]}, "
                f"these arguments {self.header['hash'][:12]}): choose another output file or "
                f"delete it"
            )


def _save_npz(path: Path, arrays: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with writing(path), open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    with writing(path):
        os.replace(tmp, path)


class _CsvStore(_Store):
    """CSV, one row per pose; tracker memory in FILE.track.npz next to it."""

    def __init__(self, path: Path, header: dict[str, Any], arrays: MapArrays,
                 names: list[str]) -> None:
        super().__init__(path, header, arrays)
        self.columns = names
        self.side = path.with_name(path.name + ".track.npz")
        self._fh: TextIO | None = None
        self._w: Any = None
        self._last_side = 0.0

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return {}, None
        header, names, found, cut = read_csv(self.path)
        self._check(header)
        axes = list(self.header["axes"])
        estimates = csv_layout(names, axes, int(self.header["n"]))
        if estimates is None:
            raise not_a_map(self.path)
        if not estimates:  # written before maps kept the error estimates: go on in its form
            log.warning("%s: written without the error estimates (an older pinflex): the "
                        "poses added now are written without them too", self.path)
            self.columns = columns(axes, int(self.header["n"]), estimates=False)
            self.estimates = False
        if cut:  # interrupted in the middle of a row: drop it
            text = self.path.read_bytes().decode("utf-8")
            with writing(self.path):
                self.path.write_text(text[: text.rfind("\n") + 1])
        rows = {row_index(self.path, r, axes, self.shape, k + 3): r
                for k, r in enumerate(found)}
        state = None
        if self.side.is_file():
            try:
                with np.load(self.side) as z:
                    if str(z["hash"]) == self.header["hash"]:
                        state = {k: z[k] for k in z.files}
            except (*DAMAGED_ZIP, KeyError):
                state = None  # a damaged memory: the caller says tracking restarts
        return rows, state

    def open(self) -> None:
        """Open for appending (writing the header of a new file)."""
        new = not self.path.exists() or self.path.stat().st_size == 0
        with writing(self.path):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "a", newline="")
            self._w = csv.writer(self._fh, lineterminator="\n")
            if new:
                self._fh.write(header_line(self.header) + "\n")
                self._w.writerow(self.columns)
                self._fh.flush()

    def append(self, flat: int, rec: dict[str, Any]) -> None:
        if self._w is None or self._fh is None:
            raise RuntimeError("map store used before it was opened")  # a programming error
        with writing(self.path):
            self._w.writerow([cell(rec[c]) for c in self.columns])
            self._fh.flush()

    def flush(self, tracker: ModeTracker | None, final: bool = False) -> None:
        # rows reach the OS at every append; to the disk (fsync), with the tracker memory,
        # at most once a second
        now = time.monotonic()
        if not final and now - self._last_side < 1.0:
            return
        if self._fh is not None:
            with writing(self.path):
                self._fh.flush()
                os.fsync(self._fh.fileno())
        if tracker is not None:
            _save_npz(self.side, {"hash": np.array(self.header["hash"]), **tracker.state()})
        self._last_side = now

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


class _NpzStore(_Store):
    """One .npz holding every array, rewritten (atomically) as poses are computed."""

    def __init__(self, path: Path, header: dict[str, Any], arrays: MapArrays) -> None:
        super().__init__(path, header, arrays)
        self.done = np.zeros(self.shape, dtype=bool)
        self.reasons: dict[int, str] = {}
        self._last = 0.0

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        if not self.path.exists():
            return {}, None
        header, z = read_npz(self.path)
        self._check(header)
        try:
            done = z["done"].astype(bool).reshape(self.shape)
            reason = z["reason"].reshape(self.shape)
            n = int(self.header["n"])
            rows: dict[int, dict[str, Any]] = {}
            for flat in np.flatnonzero(done.ravel()):
                idx = np.unravel_index(flat, self.shape)
                rows[int(flat)] = {
                    **{f"f{k + 1}_hz": z["frequencies_hz"][idx][k] for k in range(n)},
                    **{f"tracked{k + 1}_hz": z["tracked_hz"][idx][k] for k in range(n)},
                    **({f"error{k + 1}": z["error_estimate"][idx][k] for k in range(n)}
                       if "error_estimate" in z else {}),
                    "mac_min": z["mac_min"][idx], "mechanisms": z["mechanisms"][idx],
                    "stiffness": z["stiffness"][idx] if "stiffness" in z else math.nan,
                    "status": "ok" if z["ok"][idx] else "failed",
                    "reason": str(reason[idx]),
                }
        except (KeyError, ValueError, IndexError):
            raise InputFileError(f"{self.path}: the map arrays are damaged: delete the file "
                                 f"and rerun") from None
        for key, r in rows.items():  # kept when the file is rewritten
            self.append(key, r)
        state = ({k: z[k] for k in ("track_index", "track_shapes", "track_last")}
                 if "track_index" in z else None)
        return rows, state

    def append(self, flat: int, rec: dict[str, Any]) -> None:
        self.done.flat[flat] = True
        if rec["reason"]:
            self.reasons[flat] = rec["reason"]

    def flush(self, tracker: ModeTracker | None, final: bool = False) -> None:
        now = time.monotonic()
        if not final and now - self._last < 2.0:
            return
        reason = np.full(self.shape, "", dtype=object)
        for flat, r in self.reasons.items():
            reason.flat[flat] = r
        arrays = {k: v for k, v in self.arrays.live().items() if v is not None}
        extra = tracker.state() if tracker is not None else {}
        head = np.array(json.dumps(self.header, default=str))
        _save_npz(self.path, {"header": head, "done": self.done, "reason": reason.astype(str),
                              **arrays, **extra})
        self._last = now


def open_store(path: Path, header: dict[str, Any], arrays: MapArrays) -> _Store:
    """The store of a map file by its suffix (.csv or .npz); nothing is read or written yet.

    Raises:
        ConfigError: another suffix, or ``path`` is a directory.

    """
    if path.is_dir():
        raise ConfigError(f"output {path}: is a directory: give a file name ending in .csv "
                          f"or .npz")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _CsvStore(path, header, arrays, columns(list(header["axes"]),
                                                       int(header["n"])))
    if suffix == ".npz":
        return _NpzStore(path, header, arrays)
    raise ConfigError(f"output {path}: the suffix must be .csv or .npz")


