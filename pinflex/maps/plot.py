"""Map plots: one frequency of a map (a :class:`~pinflex.maps.result.MapResult`) to an image.

2-D grids become a heat map with contour lines, 1-D grids a line plot of the first modes,
more axes are reduced to their lowest value; failed, singular, highest and lowest poses are
marked. matplotlib is imported only when a plot is drawn (``pip install "pinflex[viz]"``).
This module needs no other module of maps: it draws anything shaped like a map
(:class:`MapLike`), and :class:`~pinflex.maps.result.MapResult` is one.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError, InputFileError, MissingExtraError


class MapLike(Protocol):
    """What a plot reads of a map (the fields of :class:`~pinflex.maps.result.MapResult`)."""

    @property
    def robot(self) -> str: ...  # noqa: D102
    @property
    def kind(self) -> str: ...  # noqa: D102
    @property
    def frame(self) -> str | None: ...  # noqa: D102
    @property
    def axes(self) -> tuple[str, ...]: ...  # noqa: D102
    @property
    def values(self) -> tuple[NDArray[np.float64], ...]: ...  # noqa: D102
    @property
    def units(self) -> tuple[str, ...]: ...  # noqa: D102
    @property
    def n(self) -> int: ...  # noqa: D102
    @property
    def frequencies_hz(self) -> NDArray[np.float64]: ...  # noqa: D102
    @property
    def tracked_hz(self) -> NDArray[np.float64]: ...  # noqa: D102
    @property
    def mechanisms(self) -> NDArray[np.int64]: ...  # noqa: D102
    @property
    def ok(self) -> NDArray[np.bool_]: ...  # noqa: D102


def plot_map(result: MapLike, path: str | Path, mode: int = 1, tracked: bool = False,
             title: str | None = None) -> Path:
    """Draw one frequency over the grid to an image file (PNG, SVG, PDF by suffix).

    2-D grids: a heat map with labelled contour lines; 1-D: the first modes against the axis;
    more axes: the lowest value over the axes after the first two. Failed poses are marked
    with a red x, poses with more zero-stiffness motions than most (singular) with a black
    circle, the pose of highest frequency with a star (and the lowest with a triangle).

    Args:
        result: the map.
        path: image file.
        mode: which frequency (1-based).
        tracked: draw the followed mode instead of the mode-th lowest.
        title: the title (default: robot and mode).

    Returns:
        The image path.

    Raises:
        MissingExtraError: matplotlib is not installed.
        ConfigError: no such mode.
        InputFileError: the image cannot be written (a directory, no permission).

    """
    try:  # optional (pinflex[viz]): imported when a plot is drawn
        import matplotlib as mpl
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingExtraError("plots need matplotlib: pip install \"pinflex[viz]\"") from None
    if not 1 <= mode <= result.n:
        raise ConfigError(f"mode {mode} does not exist: this map has modes 1 to {result.n}")
    src = result.tracked_hz if tracked else result.frequencies_hz
    Z = src[..., mode - 1]
    fail = ~result.ok
    mech = np.where(result.ok, result.mechanisms, -1)
    typical = int(np.bincount(mech[result.ok]).argmax()) if result.ok.any() else 0
    sing = result.ok & (mech > typical)
    label = f"f{mode}" + (" (tracked)" if tracked else "")
    F = result.tracked_hz if tracked else result.frequencies_hz
    # drop axes with one value, then reduce the axes after the first two (lowest value)
    keep = [k for k, v in enumerate(result.values) if v.size > 1] or [0]
    pick = tuple(slice(None) if k in keep else 0 for k in range(len(result.values)))
    Z, fail, sing, F = Z[pick], fail[pick], sing[pick], F[pick]
    names = [result.axes[k] for k in keep]
    vals = [result.values[k] for k in keep]
    units = [result.units[k] for k in keep]
    fixed = [f"{result.axes[k]}={result.values[k][0]:g}" for k in range(len(result.values))
             if k not in keep]
    reduced = f" ({', '.join(fixed)})" if fixed else ""
    if Z.ndim > 2:
        rest = tuple(range(2, Z.ndim))
        with np.errstate(all="ignore"), _quiet_nan():
            Z = np.nanmin(Z, axis=rest)
        fail = np.all(fail, axis=rest)
        sing = np.any(sing, axis=rest)
        reduced += f", lowest over {', '.join(names[2:])}"
    fig = Figure(figsize=(7.0, 5.6) if Z.ndim == 2 else (7.0, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    lab = [f"{a} [{u}]" for a, u in zip(names, units, strict=True)]
    finite = np.isfinite(Z)
    if Z.ndim == 1:
        x = vals[0]
        for k in range(result.n):
            ax.plot(x, F[:, k], lw=2.2 if k == mode - 1 else 0.9,
                    color="C0" if k == mode - 1 else "0.6", marker="." if x.size < 40 else None,
                    label=label if k == mode - 1 else ("other modes" if k == 0 or
                                                        (mode == 1 and k == 1) else None))
        if fail.any():
            lo = np.nanmin(F) if np.any(np.isfinite(F)) else 0.0
            ax.plot(x[fail], np.full(int(fail.sum()), lo), "x", color="0.25", ms=8,
                    label="unreachable / failed")
        if sing.any():
            ax.plot(x[sing], Z[sing], "o", mfc="none", mec="magenta", ms=9, mew=1.5,
                    label="singular (extra zero-stiffness motion)")
        if finite.any():
            b, w = int(np.nanargmax(Z)), int(np.nanargmin(Z))
            ax.plot(x[b], Z[b], "*", ms=16, mfc="red", mec="k",
                    label=f"highest {label} = {Z[b]:.4g} Hz at {names[0]}={x[b]:.4g}")
            ax.plot(x[w], Z[w], "v", ms=9, mfc="white", mec="k",
                    label=f"lowest {label} = {Z[w]:.4g} Hz")
        ax.set_xlabel(lab[0])
        ax.set_ylabel("frequency [Hz]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    else:
        x, y = vals[0], vals[1]
        Zm = np.ma.masked_invalid(Z)
        cmap = mpl.colormaps["viridis"].with_extremes(bad="0.85")
        mesh = ax.pcolormesh(x, y, Zm.T, shading="nearest" if x.size > 1 and y.size > 1
                             else "auto", cmap=cmap)
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label(f"{label} [Hz]")
        if x.size > 2 and y.size > 2 and finite.sum() > 4:
            lo, hi = float(np.nanmin(Z)), float(np.nanmax(Z))
            if hi > lo:
                cs = ax.contour(x, y, Zm.T, levels=8, colors="k", linewidths=0.6, alpha=0.7)
                ax.clabel(cs, fontsize=7, fmt="%.3g")
        X, Y = np.meshgrid(x, y, indexing="ij")
        if fail.any():
            ax.plot(X[fail], Y[fail], "x", color="0.25", ms=5, mew=1.2,
                    label=f"unreachable / failed ({int(fail.sum())})")
        if sing.any():
            ax.plot(X[sing], Y[sing], "o", mfc="none", mec="magenta", ms=7, mew=1.5,
                    label=f"singular: extra zero-stiffness motion ({int(sing.sum())})")
        if finite.any():
            bi = np.unravel_index(int(np.nanargmax(Z)), Z.shape)
            wi = np.unravel_index(int(np.nanargmin(Z)), Z.shape)
            ax.plot(X[bi], Y[bi], "*", ms=22, mfc="red", mec="white", mew=1.5,
                    label=f"highest {label}: {Z[bi]:.4g} Hz at "
                          f"({names[0]}={X[bi]:.3g}, {names[1]}={Y[bi]:.3g})")
            ax.plot(X[wi], Y[wi], "v", ms=10, mfc="white", mec="k",
                    label=f"lowest {label}: {Z[wi]:.4g} Hz")
        ax.set_xlabel(lab[0])
        ax.set_ylabel(lab[1])
        if units[0] == units[1]:
            ax.set_aspect("equal", adjustable="box")
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                  frameon=False)
    space = ("the actuator grid" if result.kind == "actuators"
             else f"the workspace of frame {result.frame!r}")
    ax.set_title(title or f"{result.robot}: {label} over {space}{reduced}",
                 fontsize=10)
    fig.tight_layout()
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(p)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot write the plot: "
                             f"{exc.strerror or type(exc).__name__}") from None
    return p


@contextlib.contextmanager
def _quiet_nan() -> Iterator[None]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield
