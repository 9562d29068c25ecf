"""The result of a map: :class:`MapResult`, and the same as an xarray Dataset or a DataFrame.

xarray and pandas are optional (``pip install "pinflex[map]"``): imported when
:meth:`MapResult.to_xarray` or :meth:`MapResult.to_pandas` is called.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError, MissingExtraError, PinflexError
from pinflex.maps.job import stiffness_unit
from pinflex.maps.plot import plot_map
from pinflex.options import Options

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

MODE = "mode"
"""The name of the mode dimension of :meth:`MapResult.to_xarray` (1 = lowest)."""

LAYOUTS = ("wide", "long")
"""Layouts of :meth:`MapResult.to_pandas`."""

_RUN_ONLY = ("computed", "seconds", "out")  # how a result was obtained, not what it is
_VARIABLES = ("frequencies_hz", "tracked_hz", "error_estimate", "mac_min", "mechanisms",
              "stiffness", "ok", "reason")


def options_record(options: Options) -> dict[str, Any]:
    """Options as a dict for JSON (stiffness as [[joint, value], ...]).

    Written with ``default=str``: a field JSON cannot hold becomes text (read back as None).
    """
    return dataclasses.asdict(options)


@dataclass(frozen=True, eq=False)
class MapResult:
    """Frequencies over a grid of poses.

    Arrays are shaped like the grid, ``shape = tuple(len(v) for v in values)``, index order
    as ``axes``; entries of failed poses are NaN (``mechanisms``: -1).

    Two results are equal (``==``) when they describe the same map: every field equal (NaN
    equal to NaN) but ``computed``, ``seconds`` and ``out``, which tell how it was obtained.

    Attributes:
        robot: robot name.
        kind: "actuators" (grid over actuated joints) or "platform" (over a frame's placement).
        frame: the frame of a platform grid, else None.
        axes: axis names (actuated joints, or of x, y, z, roll, pitch, yaw).
        values: per axis, the (count,) values [m or rad].
        units: per axis, "m" or "rad" ("" when not known: a file of pinflex 0.1.0).
        n: modes per pose.
        frequencies_hz: shape + (n,) natural frequencies [Hz], ascending at each pose.
        tracked_hz: shape + (n,) the same frequencies followed by mode shape (MAC): column k
            is one mode across the grid, also where it crosses another.
        mac_min: shape, the smallest MAC of the matching at each pose (NaN where nothing to
            compare to, or not tracked).
        mechanisms: shape, number of zero-stiffness motions (-1 where failed).
        stiffness: shape, the chosen stiffness entry [N/m or N m/rad], or None.
        stiffness_entry: which entry (see :data:`pinflex.maps.job.STIFFNESS_ENTRIES`), or None.
        ok: shape, True where the pose was analysed.
        errors: grid index -> reason, for every failed pose (and where the stiffness failed).
        computed: poses analysed in this call (the others were read back from ``out``).
        seconds: wall time of this call [s].
        out: the output file (or the file read by :func:`pinflex.read_map`), or None.
        pose: {actuated joint: value [m or rad]} of the joints off an actuator grid, as given
            (flex.toml's default pose, a named pose or a dict); empty for a platform grid.
        options: the analysis options, or None when not known (a file of pinflex 0.1.0).
        stiffness_frame: the frame of ``stiffness``, or None.
        error_estimate: shape + (n,) the bound on the relative error of each of
            ``frequencies_hz`` against the full mesh as given (``ModalResult``'s
            ``error_estimate`` at that pose: 0 for the full mesh; NaN where failed), or
            None when not known (a file written before maps kept it). Column k bounds
            ``frequencies_hz[..., k]``; a tracked frequency is one of its pose's sorted
            ones, so ``error_estimate.max(axis=-1)`` bounds every frequency of a pose.

    """

    robot: str
    kind: str
    frame: str | None
    axes: tuple[str, ...]
    values: tuple[FloatArray, ...]
    units: tuple[str, ...]
    n: int
    frequencies_hz: FloatArray
    tracked_hz: FloatArray
    mac_min: FloatArray
    mechanisms: IntArray
    stiffness: FloatArray | None
    stiffness_entry: str | None
    ok: BoolArray
    errors: dict[tuple[int, ...], str] = field(repr=False)
    computed: int = 0
    seconds: float = 0.0
    out: str | None = None
    pose: dict[str, float] = field(default_factory=dict)
    options: Options | None = None
    stiffness_frame: str | None = None
    error_estimate: FloatArray | None = None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MapResult):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name))
                   for f in dataclasses.fields(self) if f.name not in _RUN_ONLY)

    __hash__ = None  # type: ignore[assignment]  # arrays inside

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid shape."""
        return tuple(v.size for v in self.values)

    def pose_at(self, index: Sequence[int]) -> dict[str, float]:
        """{axis: value} of the pose at a grid index."""
        return {a: float(v[i]) for a, v, i in zip(self.axes, self.values, index, strict=True)}

    def best(self, mode: int = 1) -> tuple[tuple[int, ...], dict[str, float], float]:
        """Find the pose of highest frequency of a mode (1-based, sorted order).

        Returns:
            (grid index, {axis: value}, frequency [Hz]).

        Raises:
            PinflexError: no pose was analysed.

        """
        return self._extreme(mode, np.nanargmax)

    def worst(self, mode: int = 1) -> tuple[tuple[int, ...], dict[str, float], float]:
        """Find the pose of lowest frequency of a mode (1-based); as :meth:`best`."""
        return self._extreme(mode, np.nanargmin)

    def _extreme(self, mode: int, fn: Callable[[FloatArray], Any]
                 ) -> tuple[tuple[int, ...], dict[str, float], float]:
        if not 1 <= mode <= self.n:
            raise ConfigError(f"mode {mode} does not exist: this map has modes 1 to {self.n}")
        f = self.frequencies_hz[..., mode - 1]
        if not np.any(np.isfinite(f)):
            raise PinflexError("no pose of the map was analysed")
        idx = tuple(int(i) for i in np.unravel_index(int(fn(f)), self.shape))
        return idx, self.pose_at(idx), float(f[idx])

    def to_dict(self) -> dict[str, Any]:
        """Summarise the map for JSON (no per-pose arrays)."""
        n_ok = int(self.ok.sum())
        d: dict[str, Any] = {
            "robot": self.robot,
            "kind": self.kind,
            "frame": self.frame,
            "axes": [
                {"name": a, "unit": u, "start": float(v[0]), "stop": float(v[-1]),
                 "count": int(v.size)}
                for a, v, u in zip(self.axes, self.values, self.units, strict=True)
            ],
            "modes": self.n,
            "poses": int(self.ok.size),
            "ok": n_ok,
            "failed": int(self.ok.size - n_ok),
            "computed": self.computed,
            "seconds": round(self.seconds, 3),
            "poses_per_s": round(self.computed / self.seconds, 2) if self.seconds > 0 else None,
            "out": self.out,
        }
        if n_ok:
            f1 = self.frequencies_hz[..., 0]
            bi, bp, bf = self.best()
            wi, wp, wf = self.worst()
            d["f1_hz"] = {"min": wf, "max": bf, "mean": float(np.nanmean(f1))}
            d["best"] = {"index": list(bi), "pose": bp, "f1_hz": bf}
            d["worst"] = {"index": list(wi), "pose": wp, "f1_hz": wf}
            mech = self.mechanisms[self.ok]
            d["mechanism_modes"] = {"min": int(mech.min()), "max": int(mech.max())}
            if self.error_estimate is not None:
                e = self.error_estimate[self.ok]
                d["error_estimate_max"] = float(np.nanmax(e)) if np.any(np.isfinite(e)) \
                    else None
            if self.stiffness is not None and np.any(np.isfinite(self.stiffness)):
                d["stiffness"] = {"entry": self.stiffness_entry,
                                  "min": float(np.nanmin(self.stiffness)),
                                  "max": float(np.nanmax(self.stiffness))}
        d["errors"] = [{"index": list(k), "pose": self.pose_at(k), "reason": v}
                       for k, v in list(self.errors.items())[:20]]
        return d

    def plot(self, path: str | Path, mode: int = 1, tracked: bool = False,
             title: str | None = None) -> Path:
        """Draw the map of one frequency to an image file; see :func:`plot_map`."""
        return plot_map(self, path, mode=mode, tracked=tracked, title=title)

    # ------------------------------------------------------------------------- tables

    def reasons(self) -> NDArray[np.str_]:
        """Shape-shaped array of the failure reason at each pose ("" where none)."""
        out = np.full(self.shape, "", dtype=object)
        for idx, text in self.errors.items():
            out[idx] = text
        return out.astype(str)

    def attrs(self) -> dict[str, str | int]:
        """What the map is of, as netCDF-safe attributes (strings and integers).

        Keys: robot, kind, modes, and where known frame, pose and options (JSON text),
        stiffness_frame, stiffness_entry, stiffness_units, source (the map file).
        """
        a: dict[str, str | int] = {"robot": self.robot, "kind": self.kind, "modes": self.n}
        if self.frame is not None:
            a["frame"] = self.frame
        if self.kind == "actuators":
            a["pose"] = json.dumps(self.pose)
        if self.options is not None:
            a["options"] = json.dumps(options_record(self.options), default=str)
        if self.stiffness_frame is not None:
            a["stiffness_frame"] = self.stiffness_frame
        if self.stiffness_entry is not None:
            a["stiffness_entry"] = self.stiffness_entry
            a["stiffness_units"] = stiffness_unit(self.stiffness_entry)
        if self.out is not None:
            a["source"] = self.out
        return a

    def to_xarray(self) -> Any:
        """The map as an :class:`xarray.Dataset`.

        Dimensions: the grid's axes (coordinates: their values, with ``units`` "m" or "rad")
        and ``mode`` (1 = lowest). Variables (each with ``units`` and ``long_name``):
        ``frequencies_hz`` and ``tracked_hz`` (axes..., mode) [Hz], ``error_estimate``
        (axes..., mode) [1] when known; ``mac_min``,
        ``mechanisms``, ``ok``, ``reason`` (the failure reason, "" where none) and, when
        mapped, ``stiffness`` [N/m or N m/rad] over the axes. ``attrs``: :meth:`attrs`
        (so ``to_netcdf`` works).

        Raises:
            MissingExtraError: xarray is not installed.
            ConfigError: an axis is named like a variable or ``mode``.

        """
        try:  # optional (pinflex[map]): imported when asked for
            import xarray as xr
        except ImportError:
            raise MissingExtraError('MapResult.to_xarray needs xarray: pip install '
                                    '"pinflex[map]" (or pip install xarray)') from None
        self._check_names()
        dims = tuple(self.axes)
        coords: dict[str, Any] = {
            a: (a, v, {"units": u} if u else {})
            for a, v, u in zip(self.axes, self.values, self.units, strict=True)
        }
        coords[MODE] = (MODE, np.arange(1, self.n + 1),
                        {"long_name": "mode number, 1 = lowest"})
        data: dict[str, Any] = {
            "frequencies_hz": (dims + (MODE,), self.frequencies_hz,
                               {"units": "Hz", "long_name": "natural frequency, ascending "
                                                            "at each pose"}),
            "tracked_hz": (dims + (MODE,), self.tracked_hz,
                           {"units": "Hz", "long_name": "natural frequency followed by mode "
                                                        "shape (MAC) across the grid"}),
            **({} if self.error_estimate is None else {"error_estimate": (
                dims + (MODE,), self.error_estimate,
                {"units": "1", "long_name": "bound on the relative error of frequencies_hz "
                                            "against the full mesh"})}),
            "mac_min": (dims, self.mac_min,
                        {"units": "1", "long_name": "smallest MAC of the mode tracking"}),
            "mechanisms": (dims, self.mechanisms,
                           {"long_name": "zero-stiffness motions, -1 where failed"}),
            "ok": (dims, self.ok, {"long_name": "pose analysed"}),
            "reason": (dims, self.reasons(), {"long_name": "why the pose failed"}),
        }
        if self.stiffness is not None:
            entry = self.stiffness_entry or "min"
            data["stiffness"] = (dims, self.stiffness, {
                "units": stiffness_unit(entry),
                "long_name": f"Cartesian stiffness entry {entry!r}"
                             + (f" at frame {self.stiffness_frame!r}"
                                if self.stiffness_frame else "")})
        return xr.Dataset(data, coords=coords, attrs=self.attrs())

    def to_pandas(self, layout: str = "wide") -> Any:
        """The map as a :class:`pandas.DataFrame`, ``attrs`` as :meth:`attrs`.

        Args:
            layout: ``"wide"``: one row per pose in grid order (the rows of a CSV map),
                indexed by the axes (a MultiIndex for two axes or more), columns ``f1_hz``
                ... ``f{n}_hz``, ``tracked1_hz`` ... [Hz], ``error1`` ... ``error{n}``
                (when known), ``mac_min``, ``mechanisms``, ``stiffness`` (when mapped),
                ``ok``, ``reason``. ``"long"``: one row per pose and mode, indexed by the
                axes and ``mode`` (1 = lowest), columns ``frequencies_hz``, ``tracked_hz``
                [Hz], ``error_estimate`` (when known).

        Raises:
            MissingExtraError: pandas is not installed.
            ConfigError: an unknown layout, or an axis named ``mode`` (long layout).

        """
        try:  # optional (pinflex[map]): imported when asked for
            import pandas as pd
        except ImportError:
            raise MissingExtraError('MapResult.to_pandas needs pandas: pip install '
                                    '"pinflex[map]" (or pip install pandas)') from None
        if layout not in LAYOUTS:
            raise ConfigError(f"layout {layout!r} is unknown; valid: {', '.join(LAYOUTS)}")
        grid = [g.ravel() for g in np.meshgrid(*self.values, indexing="ij")]
        size = int(self.ok.size)
        if layout == "long":
            self._check_names()
            levels = [np.repeat(g, self.n) for g in grid] + [np.tile(np.arange(1, self.n + 1),
                                                                     size)]
            index = pd.MultiIndex.from_arrays(levels, names=[*self.axes, MODE])
            cols: dict[str, Any] = {"frequencies_hz": self.frequencies_hz.reshape(-1),
                                    "tracked_hz": self.tracked_hz.reshape(-1)}
            if self.error_estimate is not None:
                cols["error_estimate"] = self.error_estimate.reshape(-1)
        else:
            index = (pd.Index(grid[0], name=self.axes[0]) if len(grid) == 1
                     else pd.MultiIndex.from_arrays(grid, names=list(self.axes)))
            f = self.frequencies_hz.reshape(size, self.n)
            t = self.tracked_hz.reshape(size, self.n)
            cols = {f"f{k + 1}_hz": f[:, k] for k in range(self.n)}
            cols.update({f"tracked{k + 1}_hz": t[:, k] for k in range(self.n)})
            if self.error_estimate is not None:
                e = self.error_estimate.reshape(size, self.n)
                cols.update({f"error{k + 1}": e[:, k] for k in range(self.n)})
            cols.update(mac_min=self.mac_min.ravel(), mechanisms=self.mechanisms.ravel())
            if self.stiffness is not None:
                cols["stiffness"] = self.stiffness.ravel()
            cols.update(ok=self.ok.ravel(), reason=self.reasons().ravel())
        df = pd.DataFrame(cols, index=index)
        df.attrs.update(self.attrs())
        return df

    def _check_names(self) -> None:
        for a in self.axes:
            if a == MODE or a in _VARIABLES:
                raise ConfigError(f"axis {a!r} has the name of a variable of the table "
                                  f"({MODE}, {', '.join(_VARIABLES)}): rename the joint")


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        nan = a.dtype.kind in "fc" and b.dtype.kind in "fc"
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=nan))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)
