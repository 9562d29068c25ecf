"""Small-displacement kinematics of rigid offsets and joints (the seed paper, section 2).

A nodal displacement is ``u = [ux uy uz rx ry rz]`` (translations [m], small rotations
[rad], world axes). A rigid offset relates two points of one body (eq. 7); a joint relates
the nodes of two bodies, ``u_child = u_parent + H theta`` at the joint point (eq. 2),
where the columns of ``H`` (6, k) are the joint's unit motions (eqs. 3-6).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]


def skew(d: FloatArray) -> FloatArray:
    """Cross-product matrix ``D`` of ``d`` (3,), such that ``D @ r = d x r``."""
    return np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])


def rigid_offset(d: FloatArray) -> FloatArray:
    """Rigid-body displacement matrix ``G`` (6, 6) of eq. 7: ``u_B = G u_A``.

    Args:
        d: (3,) vector from point A to point B [m].
    """
    G = np.eye(6)
    G[:3, 3:] = -skew(np.asarray(d, dtype=float))
    return G


def offset_rows(d: FloatArray, rows: FloatArray) -> FloatArray:
    """``rigid_offset(d) @ rows`` without forming G: ``[t + r x d; r]`` per column.

    Args:
        d: (3,) offset [m].
        rows: (6, n) displacements (or rows of a linear map) at the first point.
    """
    d0, d1, d2 = d.tolist() if isinstance(d, np.ndarray) else (float(v) for v in d)
    if abs(d0) + abs(d1) + abs(d2) < 1e-14:  # coincident points (round-off only)
        return rows.copy()
    return offset_columns(rows, np.array([[d0, d1, d2]]))


def offset_columns(rows: FloatArray, d: FloatArray) -> FloatArray:
    """:func:`offset_rows` with one offset per column (the same numbers, column by column).

    Leading axes (poses of a map, :mod:`pinflex.core.assembly.batch`) broadcast: each
    pose's numbers are those of its own call.

    Args:
        rows: (..., 6, n) displacements (or columns of a linear map) at the first points.
        d: (..., n, 3) offset of each column [m], or (..., 1, 3) one for all; a row of zeros
            leaves its column as it is.
    """
    out = rows.copy()
    r0, r1, r2 = rows[..., 3, :], rows[..., 4, :], rows[..., 5, :]
    d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
    out[..., 0, :] += r1 * d2 - r2 * d1
    out[..., 1, :] += r2 * d0 - r0 * d2
    out[..., 2, :] += r0 * d1 - r1 * d0
    return out


def offsets(a: FloatArray, b: FloatArray) -> FloatArray:
    """(..., n, 3) ``a - b`` row by row, rows of round-off size zeroed (as :func:`offset_rows`).

    Args:
        a: (..., n, 3) end points [m] (leading axes: poses, as in :func:`offset_columns`).
        b: (..., n, 3) start points [m].
    """
    d = a - b
    ad = np.abs(d)
    d[ad[..., 0] + ad[..., 1] + ad[..., 2] < 1e-14] = 0.0
    return d


def _unit(e: FloatArray, what: str) -> FloatArray:
    e = np.asarray(e, dtype=float)
    n = float(np.linalg.norm(e))
    if n < 1e-12:
        raise ModelError(f"{what}: joint axis has zero length")
    return e / n


def prismatic(e: FloatArray) -> FloatArray:
    """Joint matrix of a prismatic joint along ``e`` (eq. 3), shape (6, 1)."""
    return np.concatenate([_unit(e, "prismatic"), np.zeros(3)])[:, None]


def revolute(e: FloatArray) -> FloatArray:
    """Joint matrix of a revolute joint about ``e`` (eq. 4), shape (6, 1)."""
    return np.concatenate([np.zeros(3), _unit(e, "revolute")])[:, None]


def universal(e1: FloatArray, e2: FloatArray) -> FloatArray:
    """Joint matrix of a universal joint with axes ``e1``, ``e2`` (eq. 5), shape (6, 2)."""
    return np.hstack([revolute(e1), revolute(e2)])


def spherical() -> FloatArray:
    """Joint matrix of a spherical joint (eq. 6) with world axes, shape (6, 3)."""
    return np.vstack([np.zeros((3, 3)), np.eye(3)])


def cylindrical(e: FloatArray) -> FloatArray:
    """Joint matrix of a cylindrical joint along ``e``: slide and turn, shape (6, 2)."""
    return np.hstack([prismatic(e), revolute(e)])


def planar(normal: FloatArray) -> FloatArray:
    """Joint matrix of a planar joint of plane normal ``normal``: two slides, one turn (6, 3)."""
    n = _unit(normal, "planar")
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    return np.hstack([prismatic(a), prismatic(b), revolute(n)])


def fixed() -> FloatArray:
    """Joint matrix of a fixed joint (no relative motion), shape (6, 0)."""
    return np.zeros((6, 0))


def free() -> FloatArray:
    """Joint matrix of a floating (free) joint, shape (6, 6)."""
    return np.eye(6)


def parallelogram(axis: FloatArray, bar: FloatArray) -> FloatArray:
    """Joint matrix of a rigid parallelogram (Pi joint), shape (6, 1).

    The coupler of a parallelogram whose bars turn about ``axis`` translates, to first
    order, along ``axis x bar`` without rotating; the coordinate is that translation [m].

    Args:
        axis: (3,) direction of the four revolute axes.
        bar: (3,) direction of the two long bars (from base side to coupler side).
    """
    t = np.cross(_unit(axis, "parallelogram axis"), _unit(bar, "parallelogram bar"))
    if np.linalg.norm(t) < 1e-9:
        raise ModelError("parallelogram: bar direction is parallel to the revolute axes")
    return prismatic(t)
