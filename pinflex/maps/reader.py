"""Reading a saved map: ``pinflex.read_map("map.csv")`` (or ``.npz``) gives back its MapResult.

The files are those ``pinflex.map(..., out=FILE)`` and ``pinflex map --out FILE`` write
(:mod:`pinflex.maps.store`); nothing is recomputed and no robot is needed. A complete file
gives a result equal (``==``) to the one the map returned. Files of pinflex 0.1.0 do not
record the axis units of an actuator grid, the pose of the joints off the grid or the
options: those come back as "" , {} and None, with a warning; files written before maps kept
the error estimates give ``error_estimate`` None. Poses a file does not hold (a map that was
interrupted) come back as failed with the reason "not computed".
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError, InputFileError
from pinflex.maps.files import MapArrays, csv_layout, read_csv, read_npz, row_index
from pinflex.maps.grid import MAX_POSES
from pinflex.maps.result import MapResult
from pinflex.options import Options

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

NOT_COMPUTED = "not computed: the map file stops before this pose (rerun the map to finish it)"
"""The reason given for a pose an interrupted map file does not hold."""


def read_map(path: str | Path) -> MapResult:
    """Read a map written by ``pinflex.map(..., out=path)`` or ``pinflex map --out path``.

    Args:
        path: the .csv or .npz file.

    Returns:
        The :class:`~pinflex.maps.result.MapResult` (``computed`` 0, ``seconds`` 0,
        ``out`` the path).

    Raises:
        ConfigError: the suffix is neither .csv nor .npz.
        InputFileError: no such file, a directory, not a pinflex map, or damaged; one line
            naming the file.

    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".npz"):
        raise ConfigError(f"{p}: a map file ends in .csv or .npz")
    if p.is_dir():
        raise InputFileError(f"{p}: is a directory, not a map file")
    if not p.exists():
        raise InputFileError(f"{p}: no such map file")
    if suffix == ".csv":
        header, names, rows, cut = read_csv(p)
        d = _describe(p, header)
        # checked by count before building the names
        counts = tuple(2 * len(d["axes"]) + k * d["n"] + 5 for k in (2, 3))
        if names is None or len(names) not in counts:
            estimates = None
        else:
            estimates = csv_layout(names, d["axes"], d["n"])
        if estimates is None:
            raise InputFileError(f"{p}: the columns are not those of this map's header: "
                                 f"the file is damaged")
        shape = tuple(c for _, _, c in d["ranges"])
        arrays = MapArrays.empty(shape, d["n"], d["stiffness_frame"] is not None)
        by_flat = {row_index(p, r, d["axes"], shape, k + 3): r for k, r in enumerate(rows)}
        arrays.put_rows(p, by_flat)
        values = d["values"] or _values_from_rows(d, by_flat)
        if cut:
            log.warning("%s: the last row is incomplete (the map was killed while writing it):"
                        " left out", p)
    else:
        header, z = read_npz(p)
        d = _describe(p, header)
        shape = tuple(c for _, _, c in d["ranges"])
        arrays = _arrays_from_npz(p, z, shape, d)
        estimates = "error_estimate" in z
        values = d["values"] or tuple(np.linspace(a, b, c) for a, b, c in d["ranges"])
    missing = np.flatnonzero(~arrays.done.ravel())
    if missing.size:
        log.warning("%s: %d of %d poses are not in the file (an interrupted map): they are "
                    "marked failed", p, missing.size, arrays.ok.size)
        for flat in missing:
            arrays.errors[int(flat)] = NOT_COMPUTED
    if d["old"]:
        log.warning("%s: written by pinflex 0.1.0: %s not recorded", p,
                    "the analysis options are" if d["kind"] == "platform" else
                    "the axis units, the pose of the joints off the grid and the analysis "
                    "options are")
    return MapResult(
        robot=d["robot"], kind=d["kind"], frame=d["frame"], axes=tuple(d["axes"]),
        values=tuple(values), units=d["units"], n=d["n"], frequencies_hz=arrays.freq,
        tracked_hz=arrays.tracked, error_estimate=arrays.bound if estimates else None,
        mac_min=arrays.mac, mechanisms=arrays.mech,
        stiffness=arrays.stiff, stiffness_entry=d["stiffness_entry"], ok=arrays.ok,
        errors={tuple(int(i) for i in np.unravel_index(k, shape)): v
                for k, v in sorted(arrays.errors.items())},
        computed=0, seconds=0.0, out=str(path), pose=d["pose"], options=d["options"],
        stiffness_frame=d["stiffness_frame"],
    )


def _describe(path: Path, h: Mapping[str, Any]) -> dict[str, Any]:
    """Check a map header and say what it describes."""
    def bad(key: str) -> InputFileError:
        return InputFileError(f"{path}: the map header is damaged (key {key!r})")

    try:
        ranges = [(float(a), float(b), int(c)) for a, b, c in h["axes"].values()]
        axes = [str(a) for a in h["axes"]]
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError):
        raise bad("axes") from None
    if not axes or any(c < 1 for _, _, c in ranges) or \
            math.prod(c for _, _, c in ranges) > MAX_POSES:
        raise bad("axes")
    d: dict[str, Any] = {"axes": axes, "ranges": ranges}
    for key, kind in (("robot", str), ("kind", str), ("n", int)):
        if not isinstance(h.get(key), kind) or isinstance(h.get(key), bool):
            raise bad(key)
        d[key] = h[key]
    if d["kind"] not in ("actuators", "platform") or d["n"] < 1:
        raise bad("kind" if d["n"] >= 1 else "n")
    for key in ("frame", "stiffness_frame", "stiffness_entry"):
        if h.get(key) is not None and not isinstance(h.get(key), str):
            raise bad(key)
        d[key] = h.get(key)
    d["old"] = "options" not in h
    d["values"] = None
    if "values" in h:
        try:
            vals = tuple(np.asarray(h["values"][a], dtype=float) for a in axes)
        except (KeyError, TypeError, ValueError):
            raise bad("values") from None
        if [v.shape for v in vals] != [(c,) for _, _, c in ranges]:
            raise bad("values")
        d["values"] = vals
    units = h.get("units")
    if units is None:
        units = ["m" if a in ("x", "y", "z") else "rad" if d["kind"] == "platform" else ""
                 for a in axes]
    if not isinstance(units, list) or len(units) != len(axes):
        raise bad("units")
    d["units"] = tuple(str(u) for u in units)
    pose = h.get("pose", {})
    try:
        d["pose"] = {str(k): float(v) for k, v in pose.items()}
    except (AttributeError, TypeError, ValueError):
        raise bad("pose") from None
    d["options"] = _options(path, h["options"]) if "options" in h else None
    return d


def _options(path: Path, rec: Any) -> Options | None:
    """Options from a header; None (with a warning) when this pinflex cannot rebuild them."""
    if not isinstance(rec, dict):
        raise InputFileError(f"{path}: the map header is damaged (key 'options')")
    known = {f.name for f in fields(Options)}
    other = sorted(set(rec) - known)
    if other:
        log.warning("%s: options %s are unknown to this pinflex: MapResult.options is None",
                    path, ", ".join(other))
        return None
    try:
        return Options(**rec)
    except ConfigError as exc:
        log.warning("%s: the options of the header are not valid here (%s): "
                    "MapResult.options is None", path, exc)
        return None


def _values_from_rows(d: Mapping[str, Any], rows: Mapping[int, Mapping[str, str]]
                      ) -> tuple[FloatArray, ...]:
    """Axis values of an old CSV: start:stop:count, overridden by what its rows say."""
    shape = tuple(c for _, _, c in d["ranges"])
    vals = [np.linspace(a, b, c) for a, b, c in d["ranges"]]
    for flat, r in rows.items():
        idx = np.unravel_index(flat, shape)
        for k, a in enumerate(d["axes"]):
            try:
                v = float(r[a])
            except (KeyError, TypeError, ValueError):
                continue  # a damaged value: start:stop:count says it
            if math.isfinite(v):
                vals[k][idx[k]] = v
    return tuple(vals)


def _arrays_from_npz(path: Path, z: Mapping[str, NDArray[Any]], shape: tuple[int, ...],
                     d: Mapping[str, Any]) -> MapArrays:
    n = int(d["n"])
    try:
        a = MapArrays(
            freq=np.asarray(z["frequencies_hz"], dtype=float).reshape(shape + (n,)),
            tracked=np.asarray(z["tracked_hz"], dtype=float).reshape(shape + (n,)),
            bound=(np.asarray(z["error_estimate"], dtype=float).reshape(shape + (n,))
                   if "error_estimate" in z else np.full(shape + (n,), np.nan)),
            mac=np.asarray(z["mac_min"], dtype=float).reshape(shape),
            mech=np.asarray(z["mechanisms"], dtype=np.int64).reshape(shape),
            stiff=(np.asarray(z["stiffness"], dtype=float).reshape(shape)
                   if d["stiffness_frame"] is not None else None),
            ok=np.asarray(z["ok"], dtype=bool).reshape(shape),
            done=np.asarray(z["done"], dtype=bool).reshape(shape),
            errors={},
        )
        reason = np.asarray(z["reason"]).reshape(shape)
    except (KeyError, ValueError, TypeError):
        raise InputFileError(f"{path}: the map arrays are damaged or missing") from None
    for flat in np.flatnonzero(a.done.ravel()):
        text = str(reason.flat[flat])
        if text:
            a.errors[int(flat)] = text
    return a
