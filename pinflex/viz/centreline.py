"""A mode's deformed geometry, without the animation: rigid motions, bent centrelines.

The pieces :func:`pinflex.viz.frames.mode_frames` draws a mode with (numpy and Pinocchio's
``exp3`` only):

* :func:`rigid_motion`: a rigid body's modal displacement ``u = [t, r]`` at ``p``, scaled
  by ``s``, as the finite motion ``x -> p + s t + exp(s [r]x) (x - p)`` (a proper
  rotation whose first-order part is the mode's ``t + r x (x - p)``);
* :func:`hermite_centreline`: a beam's centreline bent along its element shape functions
  (cubic Hermite transverse, linear axial), exactly ``s`` times the mode at the nodes;
* :class:`BeamDrawing`: how a flexible link is drawn (section shape and size, axes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

if TYPE_CHECKING:
    from pinflex.core.structure import Beam

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BeamDrawing:
    """How a flexible link is drawn.

    Attributes:
        name: link name.
        shape: "cylinder" (dims = (radius,)) or "box" (dims = (width along local y,
            height along local z)) [m].
        dims: section size for drawing [m].
        axes: (3, 3) rows = local x, y, z of the beam at rest (world coordinates).
        samples: centreline points per element (the nodes are every ``samples``-th point).
        rgba: colour.

    """

    name: str
    shape: str
    dims: tuple[float, ...]
    axes: FloatArray
    samples: int
    rgba: tuple[float, float, float, float] = (0.90, 0.45, 0.10, 1.0)


def rigid_motion(p: FloatArray, u: FloatArray, s: FloatArray) -> FloatArray:
    """World-to-world motions of a body displaced by ``s * u`` at point ``p``.

    Args:
        p: (3,) reference point [m].
        u: (6,) [tx ty tz rx ry rz] displacement at ``p`` (world axes).
        s: (n,) scale of each frame.

    Returns:
        (n, 4, 4) ``T`` with ``x' = T x``: rotation ``exp3(s r)`` about ``p``, then ``s t``.

    """
    T = np.tile(np.eye(4), (s.size, 1, 1))
    for i, si in enumerate(s):
        R = pin.exp3(si * u[3:])
        T[i, :3, :3] = R
        T[i, :3, 3] = p + si * u[:3] - R @ p
    return T


def hermite_centreline(nodes: FloatArray, disp: FloatArray, s: float, samples: int) -> FloatArray:
    """Centreline of a beam bent by ``s`` times its nodal displacements.

    Per element of axis ``e`` and length ``L``: the axial displacement is linear, the
    transverse one cubic Hermite with end slopes ``r x e`` (the Euler-Bernoulli shape
    functions in both bending planes, written without local axes).

    Args:
        nodes: (m, 3) node positions at rest [m] (a straight line).
        disp: (m, 6) nodal displacements [ux uy uz rx ry rz] (world axes).
        s: scale.
        samples: points per element.

    Returns:
        ((m - 1) * samples + 1, 3) points [m]; node i is point ``i * samples``.

    """
    xi = np.linspace(0.0, 1.0, samples + 1)[:-1]
    h1 = 1 - 3 * xi**2 + 2 * xi**3
    h2 = xi - 2 * xi**2 + xi**3
    h3 = 3 * xi**2 - 2 * xi**3
    h4 = -(xi**2) + xi**3
    out = []
    for a in range(nodes.shape[0] - 1):
        x1, x2 = nodes[a], nodes[a + 1]
        L = float(np.linalg.norm(x2 - x1))
        e = (x2 - x1) / L
        t1, t2 = s * disp[a, :3], s * disp[a + 1, :3]
        r1, r2 = s * disp[a, 3:], s * disp[a + 1, 3:]
        a1, a2 = t1 @ e, t2 @ e
        w1, w2 = t1 - a1 * e, t2 - a2 * e
        q1, q2 = np.cross(r1, e), np.cross(r2, e)
        pos = x1[None] + (xi * L)[:, None] * e[None]
        pos += ((1 - xi) * a1 + xi * a2)[:, None] * e[None]
        pos += h1[:, None] * w1 + (h2 * L)[:, None] * q1 + h3[:, None] * w2 + (h4 * L)[:, None] * q2
        out.append(pos)
    out.append((nodes[-1] + s * disp[-1, :3])[None])
    return np.vstack(out)


def _beam_drawing(beam: Beam, samples: int) -> BeamDrawing:
    from pinflex.core.elements.beam import local_axes

    sec = beam.section
    ends = beam.nodes[:1], beam.nodes[-1:]
    R = local_axes(ends[0], ends[1], np.stack([beam.z_ref, beam.x_ref])[None])[0]
    if sec.shape == "rectangle" and len(sec.dims) == 2:
        return BeamDrawing(beam.name, "box", tuple(sec.dims), R, samples)
    if sec.shape in ("circle", "tube") and sec.dims:
        return BeamDrawing(beam.name, "cylinder", (sec.dims[0],), R, samples)
    return BeamDrawing(beam.name, "cylinder", (math.sqrt(sec.A / math.pi),), R, samples)
