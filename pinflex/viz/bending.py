"""A flexible link's own geometry bent with its mode: the beam field anywhere, skinning, slices.

The beam of a flexible link is drawn through its element shape functions (see
:func:`pinflex.viz.centreline.hermite_centreline`): at an axial coordinate ``x`` of an element
of axis ``e`` and length ``L`` (``xi = x / L``),

* the centreline moves by ``w(x)``: linear axial part, cubic Hermite transverse part with
  end slopes ``r x e``;
* the cross-section turns by ``theta(x) = e x w'(x)`` about the transverse axes (the
  Euler-Bernoulli section stays normal to the bent centreline) plus the linearly
  interpolated twist ``((1 - xi) r1 + xi r2) . e`` about ``e``.

At a node, ``w`` and ``theta`` are exactly the nodal translation and rotation.

A point ``v`` of the link's geometry at axial coordinate ``x`` (its projection on the beam
axis, clamped to the beam's ends) and offset ``d = v - c0(x)`` from the undeformed
centreline is drawn, for a frame of scale ``s``, at ``c0(x) + s w(x) + exp(s [theta(x)]x) d``
(:func:`skin`, a proper rotation whose first-order part is the linear mode). A renderer
that can only move rigid objects (meshcat's animations) cuts the geometry into slices
along the axis (:func:`slice_mesh`) and moves each slice with the beam at its mid-station
(:func:`station_motions`); slices are thin, so the two drawings differ by about a slice's
half-length times the section's rotation change across it.

numpy, Pinocchio's ``exp3`` and trimesh (for cutting meshes) only.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.errors import InputFileError
from pinflex.io.meshes import load_mesh
from pinflex.viz.visuals import GREY

if TYPE_CHECKING:
    from pinflex.viz.visuals import Visual

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)


def beam_field(nodes: FloatArray, disp: FloatArray, x: FloatArray) -> FloatArray:
    """Displacement and section rotation of a beam at axial coordinates.

    Args:
        nodes: (m, 3) node positions at rest, on a straight line [m].
        disp: (m, 6) nodal displacements [ux uy uz rx ry rz] (world axes) [m, rad].
        x: (k,) distances from node 0 along the beam [m]; clamped to [0, length].

    Returns:
        (k, 6) [w, theta] at those stations (world axes) [m, rad].

    """
    nodes = np.asarray(nodes, dtype=float)
    disp = np.asarray(disp, dtype=float)
    seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    x = np.clip(np.asarray(x, dtype=float), 0.0, cum[-1])
    a = np.clip(np.searchsorted(cum, x, side="right") - 1, 0, len(seg) - 1)
    L = seg[a]
    e = (nodes[a + 1] - nodes[a]) / L[:, None]
    xi = ((x - cum[a]) / L)[:, None]
    t1, t2 = disp[a, :3], disp[a + 1, :3]
    r1, r2 = disp[a, 3:], disp[a + 1, 3:]
    a1 = np.sum(t1 * e, axis=1, keepdims=True)
    a2 = np.sum(t2 * e, axis=1, keepdims=True)
    w1, w2 = t1 - a1 * e, t2 - a2 * e
    q1, q2 = np.cross(r1, e), np.cross(r2, e)
    h1, h2 = 1 - 3 * xi**2 + 2 * xi**3, xi - 2 * xi**2 + xi**3
    h3, h4 = 3 * xi**2 - 2 * xi**3, -(xi**2) + xi**3
    w = ((1 - xi) * a1 + xi * a2) * e + h1 * w1 + h2 * L[:, None] * q1 + h3 * w2 \
        + h4 * L[:, None] * q2
    # derivatives with respect to x (d/dx = d/dxi / L)
    d1, d2 = (-6 * xi + 6 * xi**2) / L[:, None], 1 - 4 * xi + 3 * xi**2
    d3, d4 = (6 * xi - 6 * xi**2) / L[:, None], -2 * xi + 3 * xi**2
    slope = d1 * w1 + d2 * q1 + d3 * w2 + d4 * q2
    twist = np.sum(((1 - xi) * r1 + xi * r2) * e, axis=1, keepdims=True)
    theta = np.cross(e, slope) + twist * e
    return np.hstack([w, theta])


def axial_coordinate(nodes: FloatArray, points: FloatArray) -> FloatArray:
    """Distance from node 0 along the beam axis of each point's projection [m], (k,)."""
    x0, x1 = nodes[0], nodes[-1]
    e = (x1 - x0) / np.linalg.norm(x1 - x0)
    return np.asarray((np.asarray(points, dtype=float) - x0) @ e)


def _motion(c0: FloatArray, u: FloatArray, s: float) -> FloatArray:
    """(4, 4) world-to-world motion: rotate by exp(s theta) about c0, translate by s w."""
    T = np.eye(4)
    R = pin.exp3(s * u[3:])
    T[:3, :3] = R
    T[:3, 3] = c0 + s * u[:3] - R @ c0
    return T


def skin(nodes: FloatArray, disp: FloatArray, points: FloatArray, s: float) -> FloatArray:
    """Where points of a flexible link's geometry are drawn when the beam is bent by ``s``.

    Args:
        nodes: (m, 3) beam nodes at rest [m].
        disp: (m, 6) nodal displacements (world axes).
        points: (k, 3) points of the link's geometry at rest (world) [m].
        s: scale of the frame (``amplitude * sin(phase)``).

    Returns:
        (k, 3) drawn positions [m].

    """
    P = np.asarray(points, dtype=float)
    x = axial_coordinate(nodes, P)
    length = float(np.linalg.norm(nodes[-1] - nodes[0]))
    e = (nodes[-1] - nodes[0]) / length
    xc = np.clip(x, 0.0, length)
    c0 = nodes[0] + xc[:, None] * e
    u = beam_field(nodes, disp, xc)
    out = np.empty_like(P)
    for i in range(P.shape[0]):
        R = pin.exp3(s * u[i, 3:])
        out[i] = c0[i] + s * u[i, :3] + R @ (P[i] - c0[i])
    return out


def station_motions(nodes: FloatArray, disp: FloatArray, x: float,
                    scale: FloatArray) -> FloatArray:
    """(n, 4, 4) motion of the cross-section at axial coordinate ``x`` for each frame."""
    length = float(np.linalg.norm(nodes[-1] - nodes[0]))
    e = (nodes[-1] - nodes[0]) / length
    xc = min(max(float(x), 0.0), length)
    c0 = nodes[0] + xc * e
    u = beam_field(nodes, disp, np.array([xc]))[0]
    return np.stack([_motion(c0, u, float(s)) for s in scale])


# ---------------------------------------------------------------- geometry as triangles


def visual_mesh(v: Visual) -> Any:
    """The visual as a ``trimesh.Trimesh`` in its link frame (primitives triangulated).

    Returns:
        The mesh, or None for a "line" visual or a mesh file trimesh cannot read.

    """
    import trimesh

    if v.kind == "box":
        m = trimesh.creation.box(extents=v.size)
    elif v.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=v.size[0], height=v.size[1], sections=32)
    elif v.kind == "sphere":
        m = trimesh.creation.icosphere(subdivisions=2, radius=v.size[0])
    elif v.kind == "mesh" and v.mesh is not None:
        try:
            m = load_mesh(v.mesh, f"link {v.link!r}")
        except InputFileError as exc:
            log.warning("%s; not drawn", exc)
            return None
        if len(v.size) == 3:
            m.apply_scale(np.asarray(v.size, dtype=float))
    else:
        return None
    m.apply_transform(v.origin)
    return m


@dataclass(frozen=True)
class Slice:
    """A piece of a flexible link's geometry between two stations, moved as one.

    Attributes:
        vertices: (k, 3) at rest, world coordinates [m].
        faces: (f, 3) vertex indices.
        station: axial coordinate of the slice's middle (where the beam moves it) [m].
        rgba: colour.
        visual: name of the URDF visual it was cut from.

    """

    vertices: FloatArray
    faces: NDArray[np.int64]
    station: float
    rgba: tuple[float, float, float, float]
    visual: str


def slice_mesh(mesh: Any, nodes: FloatArray, n_slices: int, rgba: tuple[float, ...],
               name: str) -> list[Slice]:
    """Cut a mesh (world coordinates at rest) by planes normal to the beam axis.

    The stations split the beam into ``n_slices`` equal pieces; geometry beyond the beam's
    ends (bosses past the joints) belongs to the first or last slice. Slices are open
    (not capped): side by side they draw the whole surface.

    Returns:
        The non-empty slices, in order along the beam.

    """
    import trimesh

    length = float(np.linalg.norm(nodes[-1] - nodes[0]))
    e = (nodes[-1] - nodes[0]) / length
    cuts = np.linspace(0.0, length, n_slices + 1)
    out: list[Slice] = []
    colour = (float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3]))
    for j in range(n_slices):
        piece = mesh
        if j > 0:
            piece = trimesh.intersections.slice_mesh_plane(piece, e, nodes[0] + cuts[j] * e)
        if j < n_slices - 1 and piece is not None and len(piece.faces):
            piece = trimesh.intersections.slice_mesh_plane(piece, -e,
                                                           nodes[0] + cuts[j + 1] * e)
        if piece is None or len(piece.faces) == 0:
            continue
        out.append(Slice(np.asarray(piece.vertices, dtype=float),
                         np.asarray(piece.faces, dtype=np.int64),
                         float(0.5 * (cuts[j] + cuts[j + 1])), colour, name))
    return out


def merge_slices(pieces: list[Slice]) -> Slice:
    """One slice holding several (for drawing an undeformed link as one object)."""
    offsets = np.cumsum([0] + [len(p.vertices) for p in pieces[:-1]])
    return Slice(np.vstack([p.vertices for p in pieces]),
                 np.vstack([p.faces + o for p, o in zip(pieces, offsets, strict=True)]),
                 float(np.mean([p.station for p in pieces])), pieces[0].rgba, pieces[0].visual)


def slice_geometry(slices: dict[str, list[tuple[Slice, FloatArray]]]) -> dict[str, list[Slice]]:
    """The cut geometry of :func:`link_slices` without its motions (to reuse for other modes)."""
    return {b: [sl for sl, _ in pieces] for b, pieces in slices.items()}


def link_slices(f: Any, per_element: int | None = None,
                geometry: dict[str, list[Slice]] | None = None
                ) -> dict[str, list[tuple[Slice, FloatArray]]]:
    """Every flexible link's URDF visuals cut into slices, with each slice's motions.

    Args:
        f: the :class:`~pinflex.viz.frames.Frames` of a mode.
        per_element: slices per beam element (default: half the centreline samples,
            at least 2).

        geometry: the slices already cut for another mode of the same robot at the same
            pose (:func:`slice_geometry`): only their motions are computed.

    Returns:
        {flexible link: [(slice, (n, 4, 4) world-to-world motion per frame)]}; links
        without a drawable visual are absent (they are drawn as a tube of their section).

    """
    out: dict[str, list[tuple[Slice, FloatArray]]] = {}
    if geometry is not None:
        for link, cut in geometry.items():
            nodes, disp = f.beam_node_points(link), f.beam_disp[link]
            out[link] = [(sl, station_motions(nodes, disp, sl.station, f.scale)) for sl in cut]
        return out
    for link, visuals in f.beam_visuals.items():
        nodes = f.beam_node_points(link)
        disp = f.beam_disp[link]
        per = per_element or max(2, (f.beams[link].samples + 1) // 2)
        n = per * (nodes.shape[0] - 1)
        pieces: list[tuple[Slice, FloatArray]] = []
        for v in visuals:
            mesh = visual_mesh(v)
            if mesh is None:
                continue
            rest = f.beam_visual_rest[v.name] @ np.linalg.inv(v.origin)
            mesh.apply_transform(rest)  # link frame -> world at rest
            rgba = f.beams[link].rgba if v.rgba == GREY else v.rgba
            for sl in slice_mesh(mesh, nodes, n, rgba, v.name):
                pieces.append((sl, station_motions(nodes, disp, sl.station, f.scale)))
        if pieces:
            out[link] = pieces
    return out
