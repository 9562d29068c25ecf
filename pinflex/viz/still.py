"""Still pictures of modes with matplotlib: one mode, or several in a grid.

Each panel shows the robot at the moment of largest displacement (a quarter period):
rigid links' URDF visuals and the flexible links' own geometry bent with the beam
(shaded), over the undeformed robot's outline in grey. Titles sit above the axes, clear
of the tick labels.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError, MissingExtraError
from pinflex.viz.bending import Slice, link_slices, slice_geometry, visual_mesh
from pinflex.viz.frames import Frames, mode_frames
from pinflex.viz.objects import INSTALL
from pinflex.viz.scene import camera_for, displacement_colours
from pinflex.viz.visuals import GREY, Visual

if TYPE_CHECKING:
    from pinflex.results import ModalResult
    from pinflex.robot.robot import Robot

__all__ = ["write_png"]

FloatArray = NDArray[np.float64]
LIGHT = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise MissingExtraError(
            f"--png needs matplotlib, which is not installed: {INSTALL}") from exc
    return plt


def _outline(v: Visual) -> list[FloatArray]:
    """Polylines (link frame) outlining a visual: its bounding box edges, or its line."""
    if v.kind == "line" and v.points is not None:
        return [np.asarray(v.points)]
    c = v.extent_points()  # 8 corners, index 4 i + 2 j + k
    if len(c) != 8:
        return []
    edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5),
             (2, 6), (3, 7)]
    return [c[[a, b]] for a, b in edges]


def _shade(rgba: tuple[float, ...], normals: FloatArray) -> FloatArray:
    lam = 0.45 + 0.55 * np.abs(normals @ LIGHT)
    base = np.asarray(rgba[:3], dtype=float)
    return np.c_[np.clip(lam[:, None] * base[None], 0, 1), np.ones(len(lam))]


def _panel(ax: Any, f: Frames, camera: str | None, colour: str, axes: bool,
           geometry: dict[str, list[Slice]] | None) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    k = int(np.argmax(f.scale))
    slices = link_slices(f, geometry=geometry)
    cols = displacement_colours(f, slices) if colour == "displacement" else {}
    tris: list[FloatArray] = []
    face_cols: list[FloatArray] = []
    allp: list[FloatArray] = []

    def add(V: FloatArray, F: Any, rgba: tuple[float, ...]) -> None:
        t = V[np.asarray(F)]
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
        tris.append(t)
        face_cols.append(_shade(rgba, n))
        allp.append(V)

    for v in f.visuals:
        M0, Mk = f.link_rest[v.link], f.link_placements[v.link][k]
        for ln in _outline(v):
            r = ln @ M0[:3, :3].T + M0[:3, 3]
            ax.plot(*r.T, color="0.6", lw=0.7, alpha=0.7)
            allp.append(r)
        mesh = visual_mesh(v)
        rgba = cols.get(v.name, v.rgba if v.rgba != GREY else (0.45, 0.47, 0.52, 1.0))
        if mesh is not None:
            add(np.asarray(mesh.vertices) @ Mk[:3, :3].T + Mk[:3, 3], mesh.faces, rgba)
        elif v.kind == "line" and v.points is not None:
            ax.plot(*(v.points @ Mk[:3, :3].T + Mk[:3, 3]).T, color=rgba[:3], lw=1.5)
    for b, pieces in slices.items():
        ax.plot(*f.rest_centrelines[b].T, color="0.55", lw=1.5, ls="--", alpha=0.8)
        for j, (sl, T) in enumerate(pieces):
            V = sl.vertices @ T[k, :3, :3].T + T[k, :3, 3]
            add(V, sl.faces, cols.get(f"{b}/{j}", sl.rgba))
    for b, c in f.centrelines.items():
        if b in slices:
            continue
        c0 = f.rest_centrelines[b]
        ax.plot(*c0.T, color="0.6", lw=2.5, ls="--", alpha=0.7)
        ax.plot(*c[k].T, color=cols.get(f"{b}/tube/0", f.beams[b].rgba)[:3], lw=4)
        allp += [c0, c[k]]
    if tris:
        ax.add_collection3d(Poly3DCollection(np.concatenate(tris), facecolors=np.vstack(
            face_cols), edgecolors="none", linewidths=0))
    P = np.vstack(allp) if allp else np.zeros((1, 3))
    lo, hi = P.min(0), P.max(0)
    span = np.maximum(hi - lo, 0.02 * max(float(np.max(hi - lo)), 1e-3))
    mid = 0.5 * (lo + hi)
    ax.set_box_aspect(tuple(span))
    for setter, m, s in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, span, strict=True):
        setter(m - s / 2, m + s / 2)
    d = camera_for(f, camera, slices).direction
    ax.view_init(elev=math.degrees(math.asin(max(-1.0, min(1.0, d[2])))),
                 azim=math.degrees(math.atan2(d[1], d[0])))
    if not axes:
        ax.set_axis_off()
        return
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.set_zlabel("z [m]", fontsize=8)
    ax.tick_params(labelsize=7)
    from matplotlib.ticker import MaxNLocator

    for i, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):  # fewer ticks on short axes
        axis.set_major_locator(MaxNLocator(max(2, int(round(6 * span[i] / span.max())))))
    # A flat axis (a planar robot's normal) would pile its tick labels up: drop them.
    for i, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        if span[i] < 0.08 * float(span.max()):
            axis.set_ticks([])
            axis.label.set_visible(False)


def write_png(result: ModalResult, mode: int | list[int], path: str | Path, *,
              robot: Robot | None = None, amplitude: float | None = None,
              frames: Frames | dict[int, Frames] | None = None, dpi: int = 120,
              camera: str | None = None, colour: str = "urdf",
              columns: int | None = None) -> Path:
    """Draw one mode, or several in a grid, with matplotlib (no browser).

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number (1-based), or a list of them for a grid.
        path: output image file (.png, or any format matplotlib writes).
        robot: the robot of ``result`` (see :func:`mode_frames`).
        amplitude: factor on the mass-normalised modes (default: visible fraction of size).
        frames: precomputed :func:`mode_frames` (one, or {mode: frames}).
        dpi: resolution [dots per inch].
        camera: view direction (see :func:`pinflex.viz.scene.camera_for`).
        colour: "urdf" or "displacement".
        columns: panels per row of a grid (default: up to 3).

    Returns:
        The path written.

    """
    plt = _pyplot()
    ks = [mode] if isinstance(mode, int) else list(mode)
    if not ks:
        raise ConfigError("write_png: no modes to draw")
    given = frames if isinstance(frames, dict) else ({ks[0]: frames} if frames else {})
    fs = [given.get(k) or mode_frames(result, k, 24, amplitude, robot) for k in ks]
    one = len(fs) == 1
    nc = 1 if one else (columns or min(3, len(fs)))
    nr = math.ceil(len(fs) / nc)
    w, h = (8.0, 6.4) if one else (4.2 * nc, 3.9 * nr + 0.5)
    fig = plt.figure(figsize=(w, h))
    top = 1.0 - (0.95 if one else 0.55) / h  # room for the figure's title, in figure units
    cell_h = top / nr
    geometry = slice_geometry(link_slices(fs[0]))  # cut once, moved per mode
    for i, f in enumerate(fs):
        r, c = divmod(i, nc)
        y0 = top - (r + 1) * cell_h
        pad = (0.0 if one else 0.35) / h  # a panel's own title line
        ax = fig.add_axes((c / nc, y0, 1.0 / nc, cell_h - pad), projection="3d")
        _panel(ax, f, camera, colour, one, geometry)
        if not one:
            fig.text((c + 0.5) / nc, y0 + cell_h - pad / 2,
                     f"mode {f.mode}: {f.frequency_hz:.4g} Hz  (x{f.amplitude:.3g})",
                     ha="center", va="center", fontsize=10)
    f0 = fs[0]
    if one:
        title = (f"{f0.title}\npose {f0.pose}; grey: undeformed; deformation "
                 f"x{f0.amplitude:.3g}, largest {f0.max_displacement * 1000:.3g} mm drawn")
    else:
        title = (f"{f0.robot}, pose {f0.pose}: modes {', '.join(str(f.mode) for f in fs)} "
                 f"(grey: undeformed)")
    fig.text(0.5, 1.0 - 0.1 / h, title, ha="center", va="top", fontsize=11)
    out = Path(path)
    try:
        fig.savefig(out, dpi=dpi, bbox_inches="tight")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the picture ({exc.strerror})") from exc
    finally:
        plt.close(fig)
    return out
