"""A mode drawn and played in a meshcat scene.

* :func:`draw` puts the robot at rest into a scene: the rigid links' URDF visuals, each
  flexible link's own visuals cut into slices (moved with the beam, see
  :mod:`pinflex.viz.bending`) or, for a link without visuals, a tube of its section; and
  a faint undeformed ghost.
* :func:`animate` plays a mode, looping, in a meshcat viewer: a
  ``pinocchio.visualize.MeshcatVisualizer`` (its own geometry is moved, its camera, grid,
  axes and background are left alone; :meth:`ModeAnimation.clear` restores what was
  hidden), a ``meshcat.Visualizer``, or a new viewer.
* :func:`drawn_points` is every drawn point of every frame (what the camera must see).

Offline pages are :mod:`pinflex.viz.page`, stills :mod:`pinflex.viz.still`, the live
server :mod:`pinflex.viz.live`. meshcat and matplotlib are the extra ``pinflex[viz]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pinflex.viz.bending import Slice, link_slices, merge_slices
from pinflex.viz.camera import Camera, frame_camera, parse_camera, view_direction
from pinflex.viz.camera import direction_from_angles as _direction
from pinflex.viz.colours import displacement_colours
from pinflex.viz.frames import Frames, mode_frames
from pinflex.viz.objects import (
    beam_segment,
    line_object,
    material,
    meshcat_module,
    segment_transforms,
    slice_object,
    visual_object,
)

if TYPE_CHECKING:
    from pinflex.results import ModalResult
    from pinflex.robot.robot import Robot

__all__ = ["ModeAnimation", "animate", "camera_for", "displacement_colours", "draw",
           "drawn_points"]

FloatArray = NDArray[np.float64]
PERIOD_S = 2.0  # [s] one period of the animation on screen
ROOT = "pinflex"
GHOST_OPACITY = 0.22
GHOST_GREY = (0.5, 0.5, 0.55, 1.0)
COLOUR_CHOICES = ("urdf", "displacement")


# ---------------------------------------------------------------- what is drawn, numerically


def _corners(P: FloatArray) -> FloatArray:
    lo, hi = P.min(0), P.max(0)
    c = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
    return np.asarray(lo + c * (hi - lo))


def _move(T: FloatArray, P: FloatArray) -> FloatArray:
    """(n, 4, 4) motions applied to (k, 3) points -> (n, k, 3)."""
    return np.asarray(np.einsum("fij,kj->fki", T[:, :3, :3], P) + T[:, None, :3, 3])


def drawn_points(f: Frames, slices: dict[str, list[tuple[Slice, FloatArray]]] | None = None
                 ) -> FloatArray:
    """Points whose convex hull holds everything drawn, for every frame.

    Rigid visuals: their bounding-box corners, moved with their link; slices of bent
    links: their bounding-box corners, moved with the slice; tubes: the centreline
    widened by the section's size.

    Returns:
        (n_frames, k, 3) [m].

    """
    slices = link_slices(f) if slices is None else slices
    out = []
    for v in f.visuals:
        out.append(_move(f.link_placements[v.link], v.extent_points()))
    for pieces in slices.values():
        for sl, T in pieces:
            out.append(_move(T, _corners(sl.vertices)))
    for b, c in f.centrelines.items():
        if b in slices:
            continue
        r = max(f.beams[b].dims)
        for o in np.vstack([np.eye(3), -np.eye(3)]) * r:
            out.append(c + o)
    if not out:
        return np.zeros((f.n_frames, 1, 3))
    return np.concatenate(out, axis=1)


def camera_for(f: Frames, camera: str | tuple[float, float] | None = None,
               slices: dict[str, list[tuple[Slice, FloatArray]]] | None = None,
               aspect: float = 1.0) -> Camera:
    """The camera that frames every frame of the animation.

    Args:
        f: the frames of a mode.
        camera: None or "auto" (:func:`~pinflex.viz.camera.view_direction`), a preset
            name, "AZIMUTH,ELEVATION" [deg], or (azimuth, elevation) [deg].
        slices: precomputed :func:`~pinflex.viz.bending.link_slices`.
        aspect: width / height of the view.

    """
    angles = parse_camera(camera) if camera is None or isinstance(camera, str) else camera
    d = view_direction(f) if angles is None else _direction(*angles)
    return frame_camera(drawn_points(f, slices), d, aspect=aspect)


# ---------------------------------------------------------------- meshcat


@dataclass
class _Drawn:
    """Paths of what :func:`draw` put in the scene, with their motions."""

    transforms: dict[str, FloatArray] = field(default_factory=dict)  # path -> (n, 4, 4)
    segments: dict[str, list[str]] = field(default_factory=dict)  # tube link -> paths


def draw(vis: Any, f: Frames, ghost: bool = True, root: str = ROOT, visuals: bool = True,
         colour: str = "urdf",
         slices: dict[str, list[tuple[Slice, FloatArray]]] | None = None) -> _Drawn:
    """Put the robot at rest into a meshcat scene (visuals, bent links, optional ghost).

    Args:
        vis: a ``meshcat.Visualizer``.
        f: the frames of a mode.
        ghost: also draw the undeformed robot, faint.
        root: scene path under which everything is drawn.
        visuals: draw the rigid links' URDF visuals (False when a Pinocchio visualizer
            already shows them).
        colour: "urdf" (the URDF's colours; flexible links without one orange) or
            "displacement" (blue still to red moving most).
        slices: precomputed :func:`~pinflex.viz.bending.link_slices`.

    """
    slices = link_slices(f) if slices is None else slices
    cols = displacement_colours(f, slices) if colour == "displacement" else {}
    drawn = _Drawn()
    layers = [("robot", None)] + ([("ghost", GHOST_OPACITY)] if ghost else [])
    for layer, op in layers:
        robot = layer == "robot"
        if visuals or not robot:
            for v in f.visuals:
                path = f"{root}/{layer}/links/{v.name}"
                rgba = cols.get(v.name, v.rgba) if robot else v.rgba
                if v.kind == "line" and v.points is not None:
                    vis[path].set_object(line_object(v.points, rgba, op or 1.0))
                    vis[path].set_transform(f.rest[v.name])
                    if robot:
                        drawn.transforms[path] = f.placements[v.name]
                    continue
                obj = visual_object(v, f.size)
                if obj is None:
                    continue
                vis[path].set_object(obj[0], material(rgba, op))
                vis[path].set_transform(f.rest[v.name] @ obj[1])
                if robot:
                    drawn.transforms[path] = f.placements[v.name] @ obj[1]
        for b, pieces in slices.items():
            if not robot:  # the ghost stands still: one object per link
                vis[f"{root}/{layer}/beams/{b}"].set_object(
                    slice_object(merge_slices([sl for sl, _ in pieces])),
                    material(GHOST_GREY, op))
                continue
            for j, (sl, T) in enumerate(pieces):
                path = f"{root}/{layer}/beams/{b}/{j}"
                rgba = cols.get(f"{b}/{j}", sl.rgba) if robot else GHOST_GREY
                vis[path].set_object(slice_object(sl), material(rgba, op))
                vis[path].set_transform(np.eye(4))
                if robot:
                    drawn.transforms[path] = T
        for b, bd in f.beams.items():
            if b in slices:
                continue
            c0 = f.rest_centrelines[b]
            T, _ = segment_transforms(c0, c0, bd.axes)
            lengths = np.linalg.norm(np.diff(c0, axis=0), axis=1)
            paths = []
            for j in range(T.shape[0]):
                path = f"{root}/{layer}/beams/{b}/tube/{j}"
                rgba = cols.get(f"{b}/tube/{j}", bd.rgba) if robot else GHOST_GREY
                vis[path].set_object(beam_segment(bd, float(lengths[j]) * 1.02),
                                     material(rgba, op))
                vis[path].set_transform(T[j])
                paths.append(path)
            if robot:
                drawn.segments[b] = paths
    return drawn


def _animation(vis: Any, f: Frames, drawn: _Drawn) -> Any:
    """Build a meshcat Animation of one period (the first frame repeated at the end)."""
    mc = meshcat_module()
    anim = mc.animation.Animation(default_framerate=f.n_frames / PERIOD_S)
    seg = {b: [segment_transforms(f.centrelines[b][i], f.rest_centrelines[b], f.beams[b].axes)
               for i in range(f.n_frames)] for b in drawn.segments}
    for k in range(f.n_frames + 1):
        i = k % f.n_frames
        with anim.at_frame(vis, k) as fr:
            for path, Ts in drawn.transforms.items():
                fr[path].set_transform(Ts[i])
            for b, paths in drawn.segments.items():
                T, st = seg[b][i]
                for j, path in enumerate(paths):
                    fr[path].set_transform(T[j])
                    fr[path].set_property("scale", "vector3", [float(st[j]), 1.0, 1.0])
    return anim


def set_camera(vis: Any, f: Frames, cam: Camera) -> None:
    """Aim meshcat's default camera (and place the grid under the robot, axes hidden).

    meshcat 0.3.2's orbit controls always look at the world origin, so the scene root
    ``/meshcat`` is shifted to put the camera's target there (pin 4.1's camera setters
    fail); only for pinflex's own viewers, never a user's.
    """
    T = np.eye(4)
    T[:3, 3] = -cam.target
    vis["/meshcat"].set_transform(T)
    X, Y, Z = cam.distance * cam.direction
    vis["/Cameras/default/rotated/<object>"].set_property("position", [X, Z, -Y])
    lo = min((c.min(0)[2] for c in f.rest_centrelines.values()), default=0.0)
    lo = min([lo] + [float(M[2, 3]) for M in f.rest.values()])
    G = np.eye(4)  # meshcat's 20 m grid shrunk to 3 robot sizes (no far band at the horizon)
    G[:3, :3] *= 3.0 * f.size / 20.0
    G[2, 3] = lo - cam.target[2] - 0.05 * f.size
    vis["/Grid"].set_transform(G)
    vis["/Axes"].set_property("visible", False)


def _is_pin_visualizer(viz: Any) -> bool:
    return hasattr(viz, "visual_model") and hasattr(viz, "viewer") and hasattr(viz, "model")


@dataclass
class ModeAnimation:
    """A mode playing in a meshcat viewer; :meth:`clear` takes it away again.

    Attributes:
        viewer: the ``meshcat.Visualizer`` drawn into.
        frames: what is played.
        root: the scene path holding pinflex's drawing.
        hidden: paths of the user's geometry hidden while the mode plays (flexible links).
        rest: {path: (4, 4)} the user's geometry placements at the result's configuration
            (put back by :meth:`clear`).

    """

    viewer: Any
    frames: Frames
    root: str = ROOT
    hidden: list[str] = field(default_factory=list)
    rest: dict[str, FloatArray] = field(default_factory=dict)

    def clear(self) -> None:
        """Stop the animation, delete pinflex's drawing, show and re-place what it moved."""
        mc = meshcat_module()
        self.viewer.set_animation(mc.animation.Animation(), play=False)
        self.viewer[self.root].delete()
        for path, M in self.rest.items():
            self.viewer[path].set_transform(M)
        for path in self.hidden:
            self.viewer[path].set_property("visible", True)

    def __enter__(self) -> ModeAnimation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.clear()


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
    camera: str | tuple[float, float] | None = None,
    colour: str = "urdf",
    frame_view: bool | None = None,
    slices: dict[str, list[tuple[Slice, FloatArray]]] | None = None,
) -> ModeAnimation:
    """Play a mode in a meshcat viewer, looping.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        viz: a ``pinocchio.visualize.MeshcatVisualizer`` whose viewer is initialised (its
            visual geometry is moved; the flexible links' geometry is hidden and drawn
            bent under ``/pinflex`` instead), a ``meshcat.Visualizer``, or None: a new
            meshcat viewer on a local server (see :func:`pinflex.viz.serve` for one bound
            to 127.0.0.1 only).
        robot: the robot of ``result`` (default: the result's own, see
            :func:`~pinflex.viz.frames.mode_frames`).
        n_frames: frames per period.
        amplitude: factor on the mass-normalised mode (default: visible fraction of size).
        ghost: draw the undeformed robot, faint.
        loop: repeat forever (else play once).
        frames: precomputed :func:`mode_frames` (then the arguments above are not used).
        camera: view direction (see :func:`camera_for`).
        colour: "urdf" or "displacement" (see :func:`draw`).
        frame_view: aim the camera, place the grid and hide the axes; default: yes for a
            ``meshcat.Visualizer``, never for a Pinocchio visualizer (the user's camera,
            grid, axes and background are theirs).
        slices: precomputed :func:`~pinflex.viz.bending.link_slices` of ``frames``.

    Returns:
        The :class:`ModeAnimation` (``.viewer`` is the ``meshcat.Visualizer``; ``clear()``
        or a ``with`` block takes the mode away).

    Raises:
        MissingExtraError: meshcat is not installed.
        ConfigError: the mode does not exist, or an unknown colour or camera.

    """
    from pinflex.errors import ConfigError

    if colour not in COLOUR_CHOICES:
        raise ConfigError(f"--color {colour!r}: expected one of {', '.join(COLOUR_CHOICES)}")
    mc = meshcat_module()
    f = frames or mode_frames(result, mode, n_frames, amplitude, robot)
    if viz is None:
        viz = mc.Visualizer()
    slices = link_slices(f) if slices is None else slices
    handle: ModeAnimation
    if _is_pin_visualizer(viz):
        vis = viz.viewer
        handle = ModeAnimation(vis, f)
        drawn = draw(vis, f, ghost=ghost, visuals=False, colour=colour, slices=slices)
        _drive_pin_geometry(viz, result, f, handle, drawn)
        frame_view = False if frame_view is None else frame_view
    else:
        vis = viz
        handle = ModeAnimation(vis, f)
        drawn = draw(vis, f, ghost=ghost, colour=colour, slices=slices)
        frame_view = True if frame_view is None else frame_view
    if frame_view:
        set_camera(vis, f, camera_for(f, camera, slices))
    vis.set_animation(_animation(vis, f, drawn), play=True,
                      repetitions=math.inf if loop else 1)
    return handle


def _drive_pin_geometry(viz: Any, result: ModalResult, f: Frames, handle: ModeAnimation,
                        drawn: _Drawn) -> None:
    """Hide a Pinocchio visualizer's flexible-link geometry; move the rest with the mode."""
    import pinocchio as pin

    vis = viz.viewer
    gm, model = viz.visual_model, viz.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(result.q, dtype=float))
    pin.updateFramePlacements(model, data)
    for g in gm.geometryObjects:
        link = model.frames[g.parentFrame].name
        path = viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
        S = np.diag(np.append(np.asarray(g.meshScale, dtype=float), 1.0))
        oMg = (data.oMi[g.parentJoint] * g.placement).homogeneous
        if link in f.beams:
            vis[path].set_property("visible", False)
            handle.hidden.append(path)
            continue
        if link not in f.link_placements:
            continue
        local = np.linalg.solve(f.link_rest[link], oMg)
        drawn.transforms[path] = f.link_placements[link] @ local @ S
        vis[path].set_transform(oMg @ S)
        handle.rest[path] = oMg @ S
