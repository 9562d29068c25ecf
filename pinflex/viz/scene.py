"""Watch a mode move: meshcat animation, a self-contained HTML page, a matplotlib still.

* :func:`mode_frames` (numpy only, from :mod:`pinflex.viz.frames`) gives the per-frame
  placements of every URDF visual and the bent centrelines of the flexible links.
* :func:`animate` plays a mode, looping, in a meshcat viewer: an existing
  ``pinocchio.visualize.MeshcatVisualizer`` (its own geometry is moved; the flexible links'
  geometry is hidden and replaced by bent tubes), a ``meshcat.Visualizer``, or a new viewer
  on a local server.
* :func:`write_html` writes one page that plays the mode offline (meshcat's viewer
  JavaScript inlined, the scene inlined as base64 msgpack: nothing is fetched).
* :func:`write_png` draws the undeformed ghost and the deformed shape with matplotlib.
* :func:`serve` starts a meshcat server bound to 127.0.0.1 only.

meshcat and matplotlib are the optional extra ``pinflex[viz]``.
"""

from __future__ import annotations

import base64
import contextlib
import html
import io
import logging
import math
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ConfigError, MissingExtraError, PinflexError
from pinflex.viz.frames import BeamDrawing, Frames, Visual, mode_frames

if TYPE_CHECKING:
    from pinflex.results import ModalResult
    from pinflex.robot.robot import Robot

__all__ = ["Frames", "LiveServer", "animate", "draw", "mode_frames", "serve", "write_html",
           "write_png"]

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

PERIOD_S = 2.0  # [s] one period of the animation on screen
ROOT = "pinflex"
GHOST_OPACITY = 0.22
INSTALL = 'pip install "pinflex[viz]"'


def _meshcat() -> Any:
    try:
        import meshcat
        import meshcat.animation  # noqa: F401
        import meshcat.geometry  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError(
            f"drawing needs meshcat, which is not installed: {INSTALL}") from exc
    return meshcat


# ---------------------------------------------------------------- a window that records


class RecordingWindow:
    """A stand-in for meshcat's ``ViewerWindow`` that keeps the scene instead of sending it.

    ``meshcat.Visualizer(window=RecordingWindow())`` (and a Pinocchio
    ``MeshcatVisualizer`` built on it) draws into it; :meth:`scene_commands` returns the
    scene as meshcat's own msgpack commands, in an order the viewer can replay.
    """

    web_url = "about:blank"
    zmq_url = ""

    def __init__(self) -> None:
        self._cmds: dict[tuple[str, str, str], bytes] = {}
        self._animation: bytes | None = None

    def send(self, command: Any) -> None:
        """Record a meshcat command (the same bookkeeping as meshcat's server)."""
        import umsgpack

        data = command.lower()
        kind, path = data["type"], data.get("path", "")
        packed = umsgpack.packb(data)
        if kind == "set_animation":
            self._animation = packed
        elif kind == "delete":
            for key in [k for k in self._cmds if k[1] == path or k[1].startswith(path + "/")]:
                del self._cmds[key]
        else:
            if kind == "set_object":
                for key in [k for k in self._cmds if k[1] == path and k[0] == "set_property"]:
                    del self._cmds[key]
            key = (kind, path, str(data.get("property", "")))
            self._cmds.pop(key, None)
            self._cmds[key] = packed

    def scene_commands(self) -> list[bytes]:
        """Return the recorded commands: objects, transforms, properties, then the animation."""
        order = {"set_object": 0, "set_transform": 1, "set_property": 2}
        cmds = sorted(self._cmds.items(), key=lambda kv: order.get(kv[0][0], 3))
        out = [v for _, v in cmds]
        if self._animation is not None:
            out.append(self._animation)
        return out

    def get_scene(self) -> str:
        """Return a self-contained HTML page of the scene (as meshcat's ``static_html``)."""
        return static_html(self.scene_commands())

    def connect_zmq(self) -> None:
        """Nothing to connect."""

    def close(self) -> None:
        """Nothing to close."""


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#pinflex-title {{ position: absolute; left: 12px; top: 10px; z-index: 10; font: 16px sans-serif;
  color: #111; background: rgba(255,255,255,0.75); padding: 4px 8px; border-radius: 4px; }}
</style></head>
<body>
<div id="pinflex-title">{title}</div>
<div id="meshcat-pane"></div>
<script>
{js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function pinflex_b64(s) {{
  var b = atob(s), a = new Uint8Array(b.length);
  for (var i = 0; i < b.length; i++) a[i] = b.charCodeAt(i);
  return a;
}}
var pinflex_scene = [
{commands}
];
for (var i = 0; i < pinflex_scene.length; i++) {{
  viewer.handle_command_bytearray(pinflex_b64(pinflex_scene[i]));
}}
</script>
</body>
</html>
"""


def static_html(commands: list[bytes], title: str = "MeshCat") -> str:
    """One HTML page that replays meshcat commands with the viewer's JavaScript inlined.

    Args:
        commands: msgpack-packed meshcat commands, in replay order.
        title: page title (also shown in a corner of the page).

    """
    mc = _meshcat()
    js_path = Path(mc.__file__).parent / "viewer" / "dist" / "main.min.js"
    js = js_path.read_text(encoding="utf-8").replace("</script", "<\\/script")
    cmds = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    return _PAGE.format(title=html.escape(title), js=js, commands=cmds)


# ---------------------------------------------------------------- meshcat objects


def _hex(rgba: tuple[float, ...]) -> int:
    r, g, b = (int(round(255 * max(0.0, min(1.0, c)))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _material(rgba: tuple[float, ...], opacity: float | None = None) -> Any:
    mg = _meshcat().geometry
    a = float(rgba[3]) if opacity is None else opacity
    return mg.MeshLambertMaterial(color=_hex(rgba), opacity=a, transparent=a < 1.0,
                                  depthWrite=a >= 1.0)


def _rotated(base: type, R: FloatArray) -> type:
    """Make a meshcat geometry class with an intrinsic rotation (meshcat flattens row-major)."""
    T = np.eye(4)
    T[:3, :3] = R
    return type(f"Rotated{base.__name__}", (base,), {"intrinsic_transform": lambda self: T.T})


_Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # three.js cylinders lie along y
_Y_TO_X = np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])


def _mesh_geometry(path: Path) -> Any:
    mg = _meshcat().geometry
    ext = path.suffix.lower()
    if ext == ".stl":
        return mg.StlMeshGeometry.from_file(str(path))
    if ext == ".obj":
        return mg.ObjMeshGeometry.from_file(str(path))
    if ext == ".dae":
        return mg.DaeMeshGeometry.from_file(str(path))
    try:
        import trimesh
    except ImportError:
        return None
    mesh = trimesh.load(str(path), force="mesh")
    return mg.ObjMeshGeometry(trimesh.exchange.obj.export_obj(mesh))


def _visual_object(v: Visual, size: float) -> tuple[Any, FloatArray] | None:
    """(meshcat geometry, extra 4x4 in the visual frame) of a URDF visual."""
    mg = _meshcat().geometry
    S = np.eye(4)
    if v.kind == "box":
        return mg.Box(list(v.size)), S
    if v.kind == "cylinder":
        return _rotated(mg.Cylinder, _Y_TO_Z)(v.size[1], v.size[0]), S
    if v.kind == "sphere":
        return mg.Sphere(v.size[0]), S
    if v.kind == "mesh" and v.mesh is not None:
        geo = _mesh_geometry(v.mesh)
        if geo is None:
            log.warning("link %r: mesh %s cannot be read without trimesh (%s); not drawn",
                        v.link, v.mesh.name, INSTALL)
            return None
        S[:3, :3] = np.diag(v.size)
        return geo, S
    return None


def _line_object(points: FloatArray, rgba: tuple[float, ...], opacity: float = 1.0) -> Any:
    mg = _meshcat().geometry
    pts = np.asarray(points, dtype=np.float32)
    seg = np.repeat(pts, 2, axis=0)[1:-1] if len(pts) > 1 else np.vstack([pts, pts])
    return mg.LineSegments(mg.PointsGeometry(seg.T),
                           mg.LineBasicMaterial(color=_hex(rgba), linewidth=3, opacity=opacity,
                                                transparent=opacity < 1.0))


def _rot_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    import pinocchio as pin

    c = np.cross(a, b)
    s, d = float(np.linalg.norm(c)), float(np.dot(a, b))
    if s < 1e-12:
        if d > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        return np.asarray(pin.exp3(math.pi * perp / np.linalg.norm(perp)))
    return np.asarray(pin.exp3(c / s * math.atan2(s, d)))


def segment_transforms(
    c: FloatArray, c0: FloatArray, axes: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Placements and axial stretch of the tube segments along a centreline.

    Args:
        c: (k, 3) centreline [m].
        c0: (k, 3) the centreline at rest [m].
        axes: (3, 3) rows = the beam's local x, y, z at rest.

    Returns:
        ((k-1, 4, 4) placements whose x axis runs along each segment, (k-1,) length ratio).

    """
    n = c.shape[0] - 1
    T = np.tile(np.eye(4), (n, 1, 1))
    stretch = np.ones(n)
    R0 = axes.T  # columns = local axes
    for j in range(n):
        d, d0 = c[j + 1] - c[j], c0[j + 1] - c0[j]
        L, L0 = float(np.linalg.norm(d)), float(np.linalg.norm(d0))
        T[j, :3, :3] = _rot_between(d0 / L0, d / L) @ R0
        T[j, :3, 3] = 0.5 * (c[j] + c[j + 1])
        stretch[j] = L / L0
    return T, stretch


def _beam_segment(b: BeamDrawing, length: float) -> Any:
    mg = _meshcat().geometry
    if b.shape == "box":
        return mg.Box([length, b.dims[0], b.dims[1]])
    cls = _rotated(mg.Cylinder, _Y_TO_X)

    def lower(self: Any, object_data: Any) -> dict[str, Any]:
        d: dict[str, Any] = mg.Cylinder.lower(self, object_data)
        d["openEnded"] = True  # no end caps: the chain of segments reads as one tube
        return d

    return type("TubeSegment", (cls,), {"lower": lower})(length, b.dims[0])


# ---------------------------------------------------------------- drawing


def _camera(vis: Any, f: Frames) -> None:
    """Aim the default camera through the scene tree (pin 4.1's camera setters fail).

    meshcat 0.3.2's orbit controls always look at the world origin, so the scene root
    ``/meshcat`` is shifted to put the robot's centre there.
    """
    pts = [c for c in f.rest_centrelines.values()] + [
        v.extent_points() @ f.link_rest[v.link][:3, :3].T + f.link_rest[v.link][:3, 3]
        for v in f.visuals]
    allp = np.vstack(pts) if pts else np.zeros((1, 3))
    lo, hi = allp.min(0), allp.max(0)
    centre = 0.5 * (lo + hi)
    T = np.eye(4)
    T[:3, 3] = -centre
    vis["/meshcat"].set_transform(T)
    d = view_direction(f)
    right = np.cross([0.0, 0.0, 1.0], d)
    if np.linalg.norm(right) < 1e-6:
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(d, right)
    P = allp - centre
    tan_v = math.tan(math.radians(75.0 / 2))  # meshcat's default vertical field of view
    need = max(float(np.abs(P @ up).max()) / tan_v,
               float(np.abs(P @ right).max()) / (tan_v * 4 / 3))
    dist = float((P @ d).max()) + 0.9 * max(need, 1e-3)
    X, Y, Z = d * dist
    vis["/Cameras/default/rotated/<object>"].set_property("position", [X, Z, -Y])
    G = np.eye(4)
    G[2, 3] = lo[2] - centre[2] - 0.05 * f.size
    vis["/Grid"].set_transform(G)
    vis["/Axes"].set_property("visible", False)


def view_direction(f: Frames) -> FloatArray:
    """Return a unit vector from the robot towards a camera that sees the mode's motion.

    Looks along the robot's thinnest direction, tilted towards its front; when the motion
    is along that direction (out-of-plane modes of planar robots) the view is lower and
    turned towards the robot's long axis, so that the bending shows.
    """
    pts = [c for c in f.rest_centrelines.values()] + [M[None, :3, 3] for M in f.rest.values()]
    P = np.vstack(pts) if pts else np.zeros((2, 3))
    P = P - P.mean(0)
    _, _, Vt = np.linalg.svd(P + 1e-12 * np.eye(P.shape[0], 3), full_matrices=False)
    n, u = Vt[2], Vt[1]
    if n[2] < 0:
        n = -n
    if u[1] > 0:
        u = -u
    disp = [(c - f.rest_centrelines[b][None]).reshape(-1, 3) for b, c in f.centrelines.items()]
    disp += [(f.placements[k][:, :3, 3] - f.rest[k][None, :3, 3]) for k in f.placements]
    D = np.vstack(disp) if disp else np.zeros((1, 3))
    tot = float(np.sum(D * D))
    frac = float(np.sum((D @ n) ** 2) / tot) if tot > 0 else 0.0
    # out-of-plane motion: a three-quarter view (turned towards the long axis too)
    a = Vt[0] if Vt[0][0] >= 0 else -Vt[0]
    side = u + frac * a
    side /= np.linalg.norm(side)
    tilt = math.radians(20.0 + 40.0 * frac)
    d = math.cos(tilt) * n + math.sin(tilt) * side
    return np.asarray(d / np.linalg.norm(d))


@dataclass
class _Drawn:
    """Paths of what :func:`draw` put in the scene."""

    visuals: dict[str, str]
    segments: dict[str, list[str]]


def draw(vis: Any, f: Frames, ghost: bool = True, root: str = ROOT,
         visuals: bool = True) -> _Drawn:
    """Put the robot at rest into a meshcat scene (visuals, beam tubes, optional ghost).

    Args:
        vis: a ``meshcat.Visualizer``.
        f: the frames of a mode.
        ghost: also draw the undeformed robot, faint.
        root: scene path under which everything is drawn.
        visuals: draw the rigid links' URDF visuals (False when a Pinocchio visualizer
            already shows them).

    """
    drawn = _Drawn({}, {})
    layers = [("robot", None)] + ([("ghost", GHOST_OPACITY)] if ghost else [])
    for layer, op in layers:
        if visuals or layer == "ghost":
            for v in f.visuals:
                path = f"{root}/{layer}/links/{v.name}"
                if v.kind == "line" and v.points is not None:
                    vis[path].set_object(_line_object(v.points, v.rgba, op or 1.0))
                    vis[path].set_transform(f.rest[v.name])
                else:
                    obj = _visual_object(v, f.size)
                    if obj is None:
                        continue
                    vis[path].set_object(obj[0], _material(v.rgba, op))
                    vis[path].set_transform(f.rest[v.name] @ obj[1])
                if layer == "robot":
                    drawn.visuals[v.name] = path
        for b, bd in f.beams.items():
            c0 = f.rest_centrelines[b]
            T, _ = segment_transforms(c0, c0, bd.axes)
            lengths = np.linalg.norm(np.diff(c0, axis=0), axis=1)
            paths = []
            for j in range(T.shape[0]):
                path = f"{root}/{layer}/beams/{b}/{j}"
                colour = bd.rgba if layer == "robot" else (0.5, 0.5, 0.55, 1.0)
                vis[path].set_object(_beam_segment(bd, float(lengths[j]) * 1.02),
                                     _material(colour, op))
                vis[path].set_transform(T[j])
                paths.append(path)
            if layer == "robot":
                drawn.segments[b] = paths
    return drawn


def _animation(vis: Any, f: Frames, drawn: _Drawn,
               extra: dict[str, FloatArray] | None = None) -> Any:
    """Build a meshcat Animation of one period (the first frame repeated at the end)."""
    mc = _meshcat()
    fps = f.n_frames / PERIOD_S
    anim = mc.animation.Animation(default_framerate=fps)
    seg = {b: [segment_transforms(f.centrelines[b][i], f.rest_centrelines[b], f.beams[b].axes)
               for i in range(f.n_frames)] for b in drawn.segments}
    for k in range(f.n_frames + 1):
        i = k % f.n_frames
        with anim.at_frame(vis, k) as fr:
            for name, path in drawn.visuals.items():
                fr[path].set_transform(f.placements[name][i])
            for path, Ts in (extra or {}).items():
                fr[path].set_transform(Ts[i])
            for b, paths in drawn.segments.items():
                T, st = seg[b][i]
                for j, path in enumerate(paths):
                    fr[path].set_transform(T[j])
                    fr[path].set_property("scale", "vector3", [float(st[j]), 1.0, 1.0])
    return anim


def _is_pin_visualizer(viz: Any) -> bool:
    return hasattr(viz, "visual_model") and hasattr(viz, "viewer") and hasattr(viz, "model")


def animate(
    result: ModalResult,
    mode: int,
    viz: Any = None,
    *,
    robot: Robot | None = None,
    n_frames: int = 24,
    amplitude: float | None = None,
    ghost: bool = True,
    loop: bool = True,
    frames: Frames | None = None,
) -> Any:
    """Play a mode in a meshcat viewer, looping.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        viz: a ``pinocchio.visualize.MeshcatVisualizer`` whose viewer is initialised (its
            visual geometry is moved; the flexible links' geometry is hidden and drawn
            bent instead), a ``meshcat.Visualizer``, or None: a new meshcat viewer on a
            local server (see :func:`serve` for one bound to 127.0.0.1 only).
        robot: the robot of ``result`` (see :func:`mode_frames`).
        n_frames: frames per period.
        amplitude: factor on the mass-normalised mode (default: visible fraction of size).
        ghost: draw the undeformed robot, faint.
        loop: repeat forever (else play once).
        frames: precomputed :func:`mode_frames` (then the arguments above are not used).

    Returns:
        The ``meshcat.Visualizer`` drawn into.

    Raises:
        MissingExtraError: meshcat is not installed.
        ConfigError: the mode does not exist.

    """
    mc = _meshcat()
    f = frames or mode_frames(result, mode, n_frames, amplitude, robot)
    if viz is None:
        viz = mc.Visualizer()
    extra: dict[str, FloatArray] = {}
    if _is_pin_visualizer(viz):
        import pinocchio as pin

        vis = viz.viewer
        flexible = set(f.beams)
        gm, model = viz.visual_model, viz.model
        data = model.createData()
        pin.forwardKinematics(model, data, np.asarray(result.q, dtype=float))
        pin.updateFramePlacements(model, data)
        for g in gm.geometryObjects:
            link = model.frames[g.parentFrame].name
            path = viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
            if link in flexible:
                vis[path].set_property("visible", False)
                continue
            if link not in f.link_placements:
                continue
            oMg = (data.oMi[g.parentJoint] * g.placement).homogeneous
            local = np.linalg.solve(f.link_rest[link], oMg)
            extra[path] = f.link_placements[link] @ local
            S = np.diag(np.append(np.asarray(g.meshScale, dtype=float), 1.0))
            vis[path].set_transform(oMg @ S)
        drawn = draw(vis, f, ghost=ghost, visuals=False)
    else:
        vis = viz
        drawn = draw(vis, f, ghost=ghost)
    _camera(vis, f)
    vis.set_animation(_animation(vis, f, drawn, extra), play=True,
                      repetitions=math.inf if loop else 1)
    return vis


# ---------------------------------------------------------------- outputs


def write_html(result: ModalResult, mode: int, path: str | Path, *, robot: Robot | None = None,
               n_frames: int = 24, amplitude: float | None = None, ghost: bool = True,
               frames: Frames | None = None) -> Path:
    """Write one self-contained HTML page that plays a mode, looping, offline.

    The title (and a label in the page) gives the robot, mode number and frequency.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        path: output file.
        robot: the robot of ``result`` (see :func:`mode_frames`).
        n_frames: frames per period.
        amplitude: factor on the mass-normalised mode (default: visible fraction of size).
        ghost: draw the undeformed robot, faint.
        frames: precomputed :func:`mode_frames` (then the arguments above are not used).

    Returns:
        The path written.

    """
    mc = _meshcat()
    f = frames or mode_frames(result, mode, n_frames, amplitude, robot)
    win = RecordingWindow()
    vis = mc.Visualizer(window=win)
    animate(result, mode, vis, frames=f, ghost=ghost)
    out = Path(path)
    try:
        out.write_text(static_html(win.scene_commands(), f.title), encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the page ({exc.strerror})") from exc
    return out


def _wire(v: Visual) -> list[FloatArray]:
    """Polylines (in the visual frame) that outline a visual, for matplotlib."""
    t = np.linspace(0, 2 * np.pi, 25)
    if v.kind == "box":
        h = 0.5 * np.array(v.size)
        c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
        lines = [np.c_[c * h[:2], np.full(5, s * h[2])] for s in (-1, 1)]
        lines += [np.array([[x * h[0], y * h[1], -h[2]], [x * h[0], y * h[1], h[2]]])
                  for x, y in c[:4]]
        return lines
    if v.kind == "cylinder":
        r, L = v.size
        lines = [np.c_[r * np.cos(t), r * np.sin(t), np.full(t.size, s * L / 2)] for s in (-1, 1)]
        for a in (0.0, np.pi / 2, np.pi, 3 * np.pi / 2):
            x, y = r * np.cos(a), r * np.sin(a)
            lines.append(np.array([[x, y, -L / 2], [x, y, L / 2]]))
        return lines
    if v.kind == "sphere":
        r = v.size[0]
        z = np.zeros(t.size)
        return [r * np.c_[np.cos(t), np.sin(t), z], r * np.c_[np.cos(t), z, np.sin(t)],
                r * np.c_[z, np.cos(t), np.sin(t)]]
    if v.kind == "line" and v.points is not None:
        return [np.asarray(v.points)]
    if v.kind == "mesh" and v.mesh is not None:
        c = v.extent_points()  # corners i, j, k in {0, 1}: index 4 i + 2 j + k
        edges = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5),
                 (2, 6), (3, 7)]
        if len(c) == 8:
            inv = np.linalg.inv(v.origin)
            loc = c @ inv[:3, :3].T + inv[:3, 3]
            return [loc[[a, b]] for a, b in edges]
    return []


def write_png(result: ModalResult, mode: int, path: str | Path, *, robot: Robot | None = None,
              amplitude: float | None = None, frames: Frames | None = None,
              dpi: int = 120) -> Path:
    """Draw a mode with matplotlib: undeformed ghost and deformed shape, no browser.

    The deformed shape is the frame of largest displacement (a quarter period); meshes are
    outlined by their bounding boxes. The title gives the robot, mode number and frequency.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        path: output image file (.png, or any format matplotlib writes).
        robot: the robot of ``result`` (see :func:`mode_frames`).
        amplitude: factor on the mass-normalised mode (default: visible fraction of size).
        frames: precomputed :func:`mode_frames` (then ``robot`` and ``amplitude`` are not used).
        dpi: resolution [dots per inch].

    Returns:
        The path written.

    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise MissingExtraError(
            f"--png needs matplotlib, which is not installed: {INSTALL}") from exc
    f = frames or mode_frames(result, mode, 24, amplitude, robot)
    k = int(np.argmax(f.scale))
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    allp = []
    for v in f.visuals:
        for ln in _wire(v):
            h = np.c_[ln, np.ones(len(ln))]
            r = (f.rest[v.name] @ h.T).T[:, :3]
            d = (f.placements[v.name][k] @ h.T).T[:, :3]
            ax.plot(*r.T, color="0.65", lw=0.8, alpha=0.6)
            ax.plot(*d.T, color=v.rgba[:3] if v.rgba != (0.62, 0.64, 0.68, 1.0) else "0.25", lw=1.2)
            allp += [r, d]
    for b, c in f.centrelines.items():
        c0 = f.rest_centrelines[b]
        ax.plot(*c0.T, color="0.6", lw=2.5, ls="--", alpha=0.7)
        ax.plot(*c[k].T, color=f.beams[b].rgba[:3], lw=4)
        allp += [c0, c[k]]
    P = np.vstack(allp) if allp else np.zeros((1, 3))
    lo, hi = P.min(0), P.max(0)
    span = np.maximum(hi - lo, 1e-3 * max(float(np.max(hi - lo)), 1e-3))
    ax.set_box_aspect(tuple(span))
    for setter, a, b in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), lo, lo + span, strict=True):
        setter(a, b)
    d = view_direction(f)
    ax.view_init(elev=math.degrees(math.asin(max(-1.0, min(1.0, d[2])))),
                 azim=math.degrees(math.atan2(d[1], d[0])))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    # A flat axis (a planar robot's normal) would pile its tick labels up: drop them.
    for k_ax, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        if span[k_ax] < 0.08 * float(span.max()):
            axis.set_ticks([])
            axis.label.set_visible(False)
    ax.set_title(f"{f.title}\n(pose {f.pose}; grey: undeformed; deformation x{f.amplitude:.3g}, "
                 f"max {f.max_displacement * 1000:.0f} mm drawn)", fontsize=10)
    out = Path(path)
    try:
        fig.savefig(out, dpi=dpi, bbox_inches="tight")
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write the picture ({exc.strerror})") from exc
    finally:
        plt.close(fig)
    return out


# ---------------------------------------------------------------- live server on 127.0.0.1


def port_free(port: int, host: str = "127.0.0.1") -> bool:
    """Tell whether a TCP port can be bound on ``host``."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _suggest(port: int) -> int:
    for p in range(port + 1, min(port + 200, 65536)):
        if port_free(p):
            return p
    return 0


@dataclass
class LiveServer:
    """A meshcat server bound to 127.0.0.1, in a child process.

    Attributes:
        url: the page to open.
        zmq_url: where drawing commands go.
        visualizer: a ``meshcat.Visualizer`` connected to it.
        process: the server process.

    """

    url: str
    zmq_url: str
    visualizer: Any
    process: subprocess.Popen[bytes]

    def close(self) -> None:
        """Stop the server (and wait for it)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_SERVER = """
import sys
import tornado.web
from meshcat.servers import zmqserver as z
class App(tornado.web.Application):
    def listen(self, port, address=None, **kw):
        return super().listen(port, address="127.0.0.1", **kw)
class Bridge(z.ZMQWebSocketBridge):
    def make_app(self):
        return App([(r"/static/(.*)", z.StaticFileHandlerNoCache,
                     {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
                    (r"/", z.WebSocketHandler, {"bridge": self})])
port = int(sys.argv[1]) or None
b = Bridge(host="127.0.0.1", port=port)
print("zmq_url=" + b.zmq_url, flush=True)
print("web_url=" + b.web_url, flush=True)
try:
    b.run()
except KeyboardInterrupt:
    pass
"""


def serve(port: int | None = None, timeout: float = 20.0) -> LiveServer:
    """Start a meshcat server that listens on 127.0.0.1 only.

    Args:
        port: web port (default: the first free one from 7000).
        timeout: seconds to wait for the server to start [s].

    Raises:
        ConfigError: the port is in use (suggesting a free one) or out of range.
        MissingExtraError: meshcat is not installed.
        PinflexError: the server did not start.

    """
    mc = _meshcat()
    if port is not None:
        if not 1 <= port <= 65535:
            raise ConfigError(f"--port {port} is not a TCP port (1 to 65535)")
        if not port_free(port):
            alt = _suggest(port)
            raise ConfigError(f"port {port} on 127.0.0.1 is in use; try --port {alt or port + 1}")
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER, str(port or 0)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    urls: dict[str, str] = {}
    t0 = time.monotonic()
    if proc.stdout is None:  # pragma: no cover - Popen was given stdout=PIPE
        raise RuntimeError("meshcat server started without a pipe")
    while len(urls) < 2:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        if "=" in line:
            k, v = line.split("=", 1)
            urls[k] = v
        if proc.poll() is not None or time.monotonic() - t0 > timeout:
            err = proc.stderr.read().decode("utf-8", "replace") if proc.stderr else ""
            if proc.poll() is None:
                proc.kill()
            last = (err.strip().splitlines() or ["no output"])[-1]
            if "Address already in use" in err and port is not None:
                alt = _suggest(port)
                raise ConfigError(f"port {port} on 127.0.0.1 is in use; try --port {alt}")
            raise PinflexError(f"the meshcat server did not start: {last}")
    with contextlib.redirect_stdout(io.StringIO()):
        win = mc.visualizer.ViewerWindow(zmq_url=urls["zmq_url"], start_server=False,
                                         server_args=[])
    return LiveServer(urls["web_url"], urls["zmq_url"], mc.Visualizer(window=win), proc)


def run_forever(server: LiveServer) -> Iterator[None]:
    """Yield every half second while the server runs (stop with Ctrl-C)."""
    while server.process.poll() is None:
        time.sleep(0.5)
        yield None
