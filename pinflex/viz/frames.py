"""What a mode looks like, frame by frame: placements and bent centrelines (numpy only).

:func:`mode_frames` turns one mode of a :class:`~pinflex.results.ModalResult` into an
animation that any renderer can play: for every URDF visual geometry of a rigid link a
4x4 world placement per frame, and for every flexible link its bent centreline per frame.

* A rigid body's modal displacement ``u = [t, r]`` at its reference point ``p`` becomes the
  finite motion ``x -> p + s t + exp(s [r]x) (x - p)`` with ``s = amplitude * sin(phase)``:
  the rotation is a proper rotation (Rodrigues), whose first-order part is the mode's
  ``t + r x (x - p)``.
* A URDF link moves with the body that contains it (a rigid group of links joined by
  fixed joints); a link that is in no body (the massless middle of a compound joint) moves
  with the closest body above it in the URDF tree, or stays put if that is the ground.
* A flexible link is drawn along its beam's element shape functions: cubic Hermite for the
  transverse displacement (node translations and slopes ``r x e``), linear for the axial
  one. At the nodes the drawn displacement is exactly ``s`` times the mode vector.

Those pieces of geometry (:func:`rigid_motion`, :func:`hermite_centreline`,
:class:`BeamDrawing`) live in :mod:`pinflex.viz.centreline` and are re-exported here.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.errors import ConfigError, PinflexError
from pinflex.viz.centreline import BeamDrawing, _beam_drawing, hermite_centreline, rigid_motion
from pinflex.viz.visuals import Visual
from pinflex.viz.visuals import mesh_bounds as mesh_bounds  # tests import it from here
from pinflex.viz.visuals import read_visuals as read_visuals  # tests import it from here

if TYPE_CHECKING:
    from pinflex.results import LinkMotion, ModalResult
    from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

VISIBLE_FRACTION = 0.10  # default: largest displacement = this fraction of the robot's size
MAX_ROTATION = 0.35  # [rad] default amplitude never rotates a body by more than this
# A proper rotation of a rigid body departs from the linear mode at second order, so its
# joints with beams (whose nodes move linearly) open by about (s r)^2 R / 2: the default
# amplitude keeps that gap below this fraction of the robot's size.
GAP_FRACTION = 0.003


@dataclass(frozen=True)
class Frames:
    """One mode as an animation (every array's first axis is the frame).

    Attributes:
        robot: robot name.
        pose: pose name.
        mode: mode number (1-based).
        frequency_hz: its natural frequency [Hz].
        amplitude: factor applied to the mass-normalised mode shape.
        phases: (n,) phase of each frame [rad]; frame i is at ``2 pi i / n``.
        scale: (n,) ``amplitude * sin(phase)``.
        visuals: the URDF visuals of the rigid links (flexible links' visuals excluded).
        rest: {visual name: (4, 4)} world placement of each visual at the pose.
        placements: {visual name: (n, 4, 4)} world placement per frame.
        link_rest: {link: (4, 4)} Pinocchio BODY frame of every non-flexible link at the pose.
        link_placements: {link: (n, 4, 4)} that frame per frame.
        beams: {flexible link: BeamDrawing}.
        rest_centrelines: {flexible link: (k, 3)} undeformed centreline [m].
        centrelines: {flexible link: (n, k, 3)} bent centreline per frame [m].
        rigid: {rigid body: (n, 4, 4)} world-to-world motion ``x -> T x`` per frame.
        beam_nodes: {flexible link: (n, m, 4, 4)} motion of each beam node's cross-section.
        size: the robot's size (bounding-box diagonal at rest) [m].
        max_displacement: largest drawn displacement [m].
        warnings: messages about what could not be drawn as described (missing meshes).
        beam_visuals: {flexible link: its URDF visuals} (drawn bent with the beam; a link
            without visuals is drawn as a tube of its section).
        beam_visual_rest: {visual name: (4, 4)} world placement at rest of each of them.
        beam_disp: {flexible link: (m, 6)} the mode's nodal displacements (world axes,
            before scaling); the nodes are ``rest_centrelines[link][::samples]``.

    """

    robot: str
    pose: str
    mode: int
    frequency_hz: float
    amplitude: float
    phases: FloatArray
    scale: FloatArray
    visuals: tuple[Visual, ...]
    rest: dict[str, FloatArray]
    placements: dict[str, FloatArray]
    link_rest: dict[str, FloatArray]
    link_placements: dict[str, FloatArray]
    beams: dict[str, BeamDrawing]
    rest_centrelines: dict[str, FloatArray]
    centrelines: dict[str, FloatArray]
    rigid: dict[str, FloatArray]
    beam_nodes: dict[str, FloatArray]
    size: float
    max_displacement: float
    warnings: tuple[str, ...] = field(default=())
    beam_visuals: dict[str, tuple[Visual, ...]] = field(default_factory=dict)
    beam_visual_rest: dict[str, FloatArray] = field(default_factory=dict)
    beam_disp: dict[str, FloatArray] = field(default_factory=dict)

    def beam_node_points(self, link: str) -> FloatArray:
        """(m, 3) rest positions of a flexible link's beam nodes [m]."""
        return np.asarray(self.rest_centrelines[link][:: self.beams[link].samples])

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.phases.size)

    @property
    def title(self) -> str:
        """``"<robot>: mode k, f Hz"`` for page titles and plots."""
        return f"{self.robot}: mode {self.mode}, {self.frequency_hz:.4g} Hz"

    def moved(self, body: str, point: FloatArray) -> FloatArray:
        """Where a point carried by a body is drawn in each frame.

        Args:
            body: a rigid body or flexible link name (as in ``result.link_motions``), or
                "ground".
            point: (3,) world position at rest [m]; on a beam it is carried by the nearest
                node's cross-section.

        Returns:
            (n, 3) positions [m].

        """
        x = np.append(np.asarray(point, dtype=float), 1.0)
        if body in self.rigid:
            return np.asarray((self.rigid[body] @ x)[:, :3])
        if body in self.beam_nodes:
            nodes = self.rest_centrelines[body][:: self.beams[body].samples]
            i = int(np.argmin(np.linalg.norm(nodes - x[:3], axis=1)))
            return np.asarray((self.beam_nodes[body][:, i] @ x)[:, :3])
        return np.repeat(x[None, :3], self.n_frames, axis=0)


def _carriers(robot: Robot, motions: dict[str, LinkMotion]) -> dict[str, str | None]:
    """URDF link -> the body it moves with (None: the ground)."""
    info = robot.urdf
    parent = {j.child: j.parent for j in info.joints.values()}
    out: dict[str, str | None] = {}
    for ln in info.links:
        cur: str | None = ln
        while cur is not None and cur not in motions:
            cur = None if cur == info.root else parent.get(cur)
        out[ln] = cur
    return out


def _find_robot(result: ModalResult, robot: Robot | None) -> Robot:
    from pinflex.robot.robot import Robot, load

    if robot is not None:
        return robot
    # The result keeps its Robot (issue 10); the attribute's name is read defensively
    # while that change lands.
    for attr in ("robot_object", "robot_obj", "robot"):
        r = getattr(result, attr, None)
        if isinstance(r, Robot):
            return r
    r = getattr(result, "robot", None)
    try:
        return load(str(r))
    except PinflexError as exc:
        raise ConfigError(
            f"drawing a mode needs the robot's URDF: pass robot=pinflex.load(...) "
            f"(robot {r!r} is not a bundled robot)"
        ) from exc


def mode_frames(
    result: ModalResult,
    mode: int,
    n_frames: int = 24,
    amplitude: float | None = None,
    robot: Robot | None = None,
    samples: int = 6,
) -> Frames:
    """Compute the animation of one mode: placements of every visual, bent centrelines.

    Args:
        result: from :func:`pinflex.modes`.
        mode: mode number, 1-based.
        n_frames: frames per period; frame i is at phase ``2 pi i / n_frames``.
        amplitude: factor on the mass-normalised mode shape; default: the largest
            displacement is 10 % of the robot's size (and no body turns by more than
            0.35 rad).
        robot: the robot the result was computed for (default: ``result.robot`` if it is
            a :class:`~pinflex.robot.robot.Robot`, else the bundled robot of that name).
        samples: centreline points per beam element.

    Returns:
        The :class:`Frames`.

    Raises:
        ConfigError: mode out of range (naming how many exist), bad amplitude or frames.

    """
    if n_frames < 2:
        raise ConfigError(f"n_frames = {n_frames} must be >= 2")
    if amplitude is not None and not (math.isfinite(amplitude) and amplitude > 0):
        raise ConfigError(f"amplitude = {amplitude} must be a positive number")
    rob = _find_robot(result, robot)
    motions = result.link_motions(mode)
    freq = float(result.frequencies_hz[mode - 1])
    structure = result.assembly.structure
    model = rob.model
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(result.q, dtype=float))
    pin.updateFramePlacements(model, data)
    flexible = {b.name for b in structure.beams}
    link_rest: dict[str, FloatArray] = {}
    for ln in rob.urdf.links:
        if ln in flexible or not model.existFrame(ln, pin.FrameType.BODY):
            continue
        link_rest[ln] = data.oMf[model.getFrameId(ln, pin.FrameType.BODY)].homogeneous.copy()
    from pinflex.viz.geometry import robot_visuals

    visuals_by_link, warnings = robot_visuals(rob)  # the URDF's, or the Pinocchio model's
    visuals = tuple(v for ln, vs in visuals_by_link.items()
                    if ln not in flexible and ln in link_rest for v in vs)
    rest = {v.name: link_rest[v.link] @ v.origin for v in visuals}
    beam_visuals: dict[str, tuple[Visual, ...]] = {}
    beam_visual_rest: dict[str, FloatArray] = {}
    for ln in flexible:
        if ln in visuals_by_link and model.existFrame(ln, pin.FrameType.BODY):
            oMl = data.oMf[model.getFrameId(ln, pin.FrameType.BODY)].homogeneous
            beam_visuals[ln] = tuple(visuals_by_link[ln])
            beam_visual_rest.update({v.name: oMl @ v.origin for v in visuals_by_link[ln]})
    carriers = _carriers(rob, motions)

    def carrier_at(ln: str, x: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        body = carriers.get(ln)
        if body is None:
            return None
        m = motions[body]
        i = int(np.argmin(np.linalg.norm(m.points - x, axis=1)))
        return m.points[i], m.displacements[i]

    # size and the default amplitude
    pts = [m.points for m in motions.values()] + [
        v.extent_points() @ link_rest[v.link][:3, :3].T + link_rest[v.link][:3, 3] for v in visuals
    ]
    allp = np.vstack(pts)
    size = max(float(np.linalg.norm(allp.max(0) - allp.min(0))), 1e-6)
    peak_t, peak_r = 0.0, 0.0
    for m in motions.values():
        if m.kind == "beam":
            peak_t = max(peak_t, float(np.linalg.norm(m.displacements[:, :3], axis=1).max()))
        peak_r = max(peak_r, float(np.linalg.norm(m.displacements[:, 3:], axis=1).max()))
    for v in visuals:
        c = carrier_at(v.link, link_rest[v.link][:3, 3])
        if c is None:
            continue
        p, u = c
        x = v.extent_points() @ link_rest[v.link][:3, :3].T + link_rest[v.link][:3, 3]
        d = u[:3] + np.cross(u[3:], x - p)
        peak_t = max(peak_t, float(np.linalg.norm(d, axis=1).max()))
    reach: dict[str, float] = {}  # rigid body -> max |r x (r x d)| over its joints [m]
    for m in motions.values():
        if m.kind == "rigid":
            peak_t = max(peak_t, float(np.linalg.norm(m.displacements[0, :3])))
    for att in [a for j in structure.joints for a in (j.parent, j.child)] + [
            a for c in structure.closures for a in (c.a, c.b)]:
        if att.body in motions and motions[att.body].kind == "rigid":
            m = motions[att.body]
            rv = m.displacements[0, 3:]
            r = float(np.linalg.norm(np.cross(rv, np.cross(rv, att.point - m.points[0]))))
            reach[att.body] = max(reach.get(att.body, 0.0), r)
    if amplitude is None:
        if peak_t <= 0.0 and peak_r <= 0.0:
            amplitude = 1.0
            log.warning("mode %d moves nothing that is drawn", mode)
        else:
            cands = [VISIBLE_FRACTION * size / peak_t] if peak_t > 0 else []
            if peak_r > 0:
                cands.append(MAX_ROTATION / peak_r)
            for R in reach.values():
                if R > 0:
                    cands.append(math.sqrt(2.0 * GAP_FRACTION * size / R))
            amplitude = min(cands)
    phases = 2.0 * np.pi * np.arange(n_frames) / n_frames
    scale = amplitude * np.sin(phases)
    # motions of bodies
    rigid = {b: rigid_motion(m.points[0], m.displacements[0], scale)
             for b, m in motions.items() if m.kind == "rigid"}
    beam_nodes = {}
    for b, m in motions.items():
        if m.kind == "beam":
            pairs = zip(m.points, m.displacements, strict=True)
            beam_nodes[b] = np.stack([rigid_motion(p, u, scale) for p, u in pairs], axis=1)
    ident = np.tile(np.eye(4), (n_frames, 1, 1))

    def link_motion(ln: str) -> FloatArray:
        body = carriers.get(ln)
        if body is None:
            return ident
        if body in rigid:
            return rigid[body]
        m = motions[body]
        i = int(np.argmin(np.linalg.norm(m.points - link_rest[ln][:3, 3], axis=1)))
        return np.asarray(beam_nodes[body][:, i])

    link_placements = {ln: link_motion(ln) @ M for ln, M in link_rest.items()}
    placements = {v.name: link_placements[v.link] @ v.origin for v in visuals}
    beams: dict[str, BeamDrawing] = {}
    rest_c: dict[str, FloatArray] = {}
    cent: dict[str, FloatArray] = {}
    for beam in structure.beams:
        m = motions[beam.name]
        beams[beam.name] = _beam_drawing(beam, samples)
        rest_c[beam.name] = hermite_centreline(m.points, m.displacements, 0.0, samples)
        cent[beam.name] = np.stack([hermite_centreline(m.points, m.displacements, float(s),
                                                       samples) for s in scale])
    max_disp = 0.0
    for name in cent:
        d = np.linalg.norm(cent[name] - rest_c[name][None], axis=-1)
        max_disp = max(max_disp, float(d.max()))
    for v in visuals:
        e = v.extent_points()
        x = np.c_[e, np.ones(len(e))]
        a = np.einsum("fij,kj->fki", placements[v.name], x)[..., :3]
        d = np.linalg.norm(a - (rest[v.name] @ x.T).T[None, :, :3], axis=-1)
        max_disp = max(max_disp, float(d.max()))
    return Frames(result.robot if isinstance(result.robot, str) else rob.name, result.pose,
                  mode, freq, float(amplitude), phases, scale, visuals, rest, placements,
                  link_rest, link_placements, beams, rest_c, cent, rigid, beam_nodes, size,
                  max_disp, tuple(warnings), beam_visuals, beam_visual_rest,
                  {b.name: np.asarray(motions[b.name].displacements) for b in structure.beams})
