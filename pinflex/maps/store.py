"""Map storage: the CSV / npz files a map writes and resumes from, and the progress bar.

A map file starts with a header carrying a hash of the map's arguments (``# pinflex-map-1
{...}`` in a CSV, a ``header`` array in an npz); a rerun reads back the poses already stored
and refuses a file written with other arguments. The CSV keeps the mode-tracking memory in
``FILE.track.npz`` next to it. :class:`Progress` draws the bar with the time left on stderr.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from pinflex.errors import PinflexError
from pinflex.maps.tracking import ModeTracker

FORMAT = "pinflex-map-1"


class _Store:
    """A map file: rows written as computed, read back on a rerun."""

    def __init__(self, path: Path, header: dict[str, Any], shape: tuple[int, ...]) -> None:
        self.path = path
        self.header = header
        self.shape = shape

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        """Rows already stored (flat index -> record) and the saved tracker memory."""
        raise NotImplementedError

    def append(self, flat: int, rec: dict[str, Any]) -> None:
        """Add one pose."""
        raise NotImplementedError

    def flush(self, tracker: ModeTracker | None, final: bool = False) -> None:
        """Make what was appended durable."""
        raise NotImplementedError

    def close(self) -> None:
        """Release the file."""

    def _refuse(self, found: str | None) -> PinflexError:
        if found is None:
            return PinflexError(f"{self.path}: exists and is not a pinflex map file: "
                                f"choose another output file or delete it")
        return PinflexError(
            f"{self.path}: was written by a map with other arguments (hash {found[:12]}, "
            f"these arguments {self.header['hash'][:12]}): choose another output file or "
            f"delete it"
        )


def _save_npz(path: Path, arrays: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class _CsvStore(_Store):
    """CSV, one row per pose; tracker memory in FILE.track.npz next to it."""

    def __init__(self, path: Path, header: dict[str, Any], shape: tuple[int, ...],
                 columns: list[str]) -> None:
        super().__init__(path, header, shape)
        self.columns = columns
        self.side = path.with_name(path.name + ".track.npz")
        self._fh: TextIO | None = None
        self._w: Any = None
        self._last_side = 0.0

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        if not self.path.exists() or self.path.stat().st_size == 0:
            return {}, None
        text = self.path.read_text()
        first, _, rest = text.partition("\n")
        found = _header_hash(first)
        if found != self.header["hash"]:
            raise self._refuse(found)
        if not text.endswith("\n"):  # interrupted in the middle of a row: drop it
            text = text[: text.rfind("\n") + 1]
            self.path.write_text(text)
            rest = text.partition("\n")[2]
        rows: dict[int, dict[str, Any]] = {}
        reader = csv.DictReader(io.StringIO(rest))
        if reader.fieldnames != self.columns:
            raise self._refuse(None)
        nax = len(self.shape)
        for r in reader:
            try:
                idx = tuple(int(r[c]) for c in self.columns[:nax])
                rows[int(np.ravel_multi_index(idx, self.shape))] = r
            except (ValueError, TypeError):
                raise PinflexError(f"{self.path}: row {reader.line_num} is damaged: "
                                   f"delete the file and rerun") from None
        state = None
        if self.side.exists():
            try:
                with np.load(self.side) as z:
                    if str(z["hash"]) == self.header["hash"]:
                        state = {k: z[k] for k in z.files}
            except (OSError, ValueError, KeyError):
                state = None
        return rows, state

    def open(self) -> None:
        """Open for appending (writing the header of a new file)."""
        new = not self.path.exists() or self.path.stat().st_size == 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "a", newline="")
        self._w = csv.writer(self._fh, lineterminator="\n")
        if new:
            self._fh.write(_header_line(self.header) + "\n")
            self._w.writerow(self.columns)
            self._fh.flush()

    def append(self, flat: int, rec: dict[str, Any]) -> None:
        if self._w is None or self._fh is None:
            raise RuntimeError("map store used before it was opened")  # a programming error
        self._w.writerow([_cell(rec[c]) for c in self.columns])
        self._fh.flush()

    def flush(self, tracker: ModeTracker | None, final: bool = False) -> None:
        # rows reach the OS at every append; to the disk (fsync), with the tracker memory,
        # at most once a second
        now = time.monotonic()
        if not final and now - self._last_side < 1.0:
            return
        if self._fh is not None:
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

    def __init__(self, path: Path, header: dict[str, Any], shape: tuple[int, ...],
                 arrays: dict[str, Any]) -> None:
        super().__init__(path, header, shape)
        self.arrays = arrays  # live references to the map's arrays
        self.done = np.zeros(shape, dtype=bool)
        self.reasons: dict[int, str] = {}
        self._last = 0.0

    def load(self) -> tuple[dict[int, dict[str, Any]], dict[str, Any] | None]:
        if not self.path.exists():
            return {}, None
        try:
            z = np.load(self.path, allow_pickle=False)
        except (OSError, ValueError):
            raise self._refuse(None) from None
        with z:
            if "header" not in z.files:
                raise self._refuse(None)
            found = json.loads(str(z["header"])).get("hash")
            if found != self.header["hash"]:
                raise self._refuse(found)
            done = z["done"].astype(bool)
            rows: dict[int, dict[str, Any]] = {}
            reason = z["reason"]
            n = int(self.header["n"])
            for flat in np.flatnonzero(done.ravel()):
                idx = np.unravel_index(flat, self.shape)
                rows[int(flat)] = {
                    **{f"f{k + 1}_hz": z["frequencies_hz"][idx][k] for k in range(n)},
                    **{f"tracked{k + 1}_hz": z["tracked_hz"][idx][k] for k in range(n)},
                    "mac_min": z["mac_min"][idx], "mechanisms": z["mechanisms"][idx],
                    "stiffness": z["stiffness"][idx] if "stiffness" in z.files else math.nan,
                    "status": "ok" if z["ok"][idx] else "failed",
                    "reason": str(reason[idx]),
                }
            state = ({k: z[k] for k in ("track_index", "track_shapes", "track_last")}
                     if "track_index" in z.files else None)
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
        arrays = {k: v for k, v in self.arrays.items() if v is not None}
        extra = tracker.state() if tracker is not None else {}
        _save_npz(self.path, {"header": np.array(json.dumps(self.header)), "done": self.done,
                              "reason": reason.astype(str), **arrays, **extra})
        self._last = now


def _header_line(header: dict[str, Any]) -> str:
    return f"# {FORMAT} " + json.dumps(header, separators=(",", ":"))


def _header_hash(line: str) -> str | None:
    prefix = f"# {FORMAT} "
    if not line.startswith(prefix):
        return None
    try:
        h = json.loads(line[len(prefix):]).get("hash")
    except (ValueError, AttributeError):
        return None
    return h if isinstance(h, str) else None


def _cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "" if not math.isfinite(float(v)) else repr(float(v))
    if isinstance(v, (np.integer,)):
        return str(int(v))
    return str(v)


def _float(v: Any) -> float:
    if v is None or v == "":
        return math.nan
    return float(v)


# ----------------------------------------------------------------------------- progress


class Progress:
    """A progress bar with the time left, on a stream (stderr), redrawn at most 5 times/s.

    Args:
        total: poses to compute.
        enabled: draw at all.
        stream: where (default: sys.stderr).

    """

    def __init__(self, total: int, enabled: bool, stream: TextIO | None = None) -> None:
        self.total = total
        self.enabled = enabled and total > 0
        self.stream = stream or sys.stderr
        self.count = 0
        self.t0 = time.monotonic()
        self._drawn = 0.0

    def update(self, k: int = 1) -> None:
        """Count ``k`` more poses."""
        self.count += k
        if self.enabled and (time.monotonic() - self._drawn > 0.2 or self.count == self.total):
            self._draw()

    def _draw(self) -> None:
        el = time.monotonic() - self.t0
        rate = self.count / el if el > 0 else 0.0
        left = (self.total - self.count) / rate if rate > 0 else math.nan
        frac = self.count / self.total
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        eta = _hms(left) if math.isfinite(left) else "?"
        self.stream.write(f"\rpinflex map [{bar}] {self.count}/{self.total} {100 * frac:3.0f}% "
                          f"{rate:7.1f} poses/s  {eta} left ")
        self.stream.flush()
        self._drawn = time.monotonic()

    def close(self) -> None:
        """End the line."""
        if self.enabled and self._drawn:
            self._draw()
            self.stream.write("\n")
            self.stream.flush()


def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
