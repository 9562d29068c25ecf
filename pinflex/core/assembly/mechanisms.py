"""Mechanisms: the zero-stiffness motions, by a rank test on the rigid-link kinematics.

A motion without strain keeps every beam rigid and every sprung joint still, so the
strain-free motions are the null space of the closure equations written in the free
joint coordinates ``t`` of the rigid-link mechanism. Its dimension does not depend on the
mesh and needs no threshold on frequencies. The rank test is made at every pose (a
singular pose has more of them); only which coordinates are involved is the topology's.

The rigid-link map ``z = S t``: a free joint coordinate is itself; a beam node moves with
every free joint between it and the ground as a rigid body,
``S[node, (j, c)] = G(x_node - p_j) H_j[:, c]`` (eqs. 7-8 with rigid links, ``p_j`` the
joint's child point); the closure equations become ``C S``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly.points import PointTable, PoseArrays
from pinflex.core.assembly.program import TreeProgram, frozen
from pinflex.core.elimination import Elimination, null_space
from pinflex.core.joints import offset_columns, offsets
from pinflex.core.rank import rank as numerical_rank
from pinflex.core.rank import scaled_parts
from pinflex.core.structure import GROUND, Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class RigidRows:
    """Rows of ``S`` over a set of z coordinates (``rows``), ready to fill per pose.

    Attributes:
        rows: the z coordinates, in order.
        unit_at, unit_t: a free joint coordinate's row (position in ``rows``) and its t.
        node_at: (6, n_pairs) rows (positions) of a node moved by a joint column.
        node_pt, joint_pt: (n_pairs,) point rows of the node and of the joint's child point.
        t, h: (n_pairs,) the joint column's t and its column of the stacked axes.
    """

    rows: IntArray
    unit_at: IntArray
    unit_t: IntArray
    node_at: IntArray
    node_pt: IntArray
    joint_pt: IntArray
    t: IntArray
    h: IntArray

    def fill(self, pose: PoseArrays, n_t: int) -> FloatArray:
        """(rows.size, n_t) these rows of ``S`` at the pose."""
        return self.fill_many(pose.points, pose.axes, n_t)

    def fill_many(self, points: FloatArray, axes: FloatArray, n_t: int) -> FloatArray:
        """(..., rows.size, n_t) :meth:`fill` at poses (points (..., n, 3), axes (..., 6, n))."""
        S = np.zeros((*points.shape[:-2], self.rows.size, n_t))
        S[..., self.unit_at, self.unit_t] = 1.0
        if self.t.size:
            d = offsets(points.take(self.node_pt, -2), points.take(self.joint_pt, -2))
            S[..., self.node_at, self.t] = offset_columns(axes.take(self.h, -1), d)
        return S


@dataclass(frozen=True)
class MechanismProgram:
    """What the rank test involves, by topology.

    Attributes:
        free_z: (n_t,) z index of each free joint coordinate (z order).
        free_coords: (joint index, column) of each.
        closure: rows of ``S`` over the coordinates the closures involve.
        all: every row of ``S`` (for the motions themselves, when there are some).
    """

    free_z: IntArray
    free_coords: tuple[tuple[int, int], ...]
    closure: RigidRows
    all: RigidRows

    @staticmethod
    def of(s: Structure, table: PointTable, prog: TreeProgram, sprung: NDArray[np.bool_],
           support: IntArray) -> MechanismProgram:
        """The program of ``s``; ``support``: the z columns of its closure rows."""
        free_coords: list[tuple[int, int]] = []
        free_z: list[int] = []
        t_of: dict[int, int] = {}  # stacked-axes column -> t
        for ji, j in enumerate(s.joints):
            h0 = int(table.theta0[ji])
            for c in range(j.dof):
                if not sprung[h0 + c]:
                    t_of[h0 + c] = len(free_z)
                    free_coords.append((ji, c))
                    free_z.append(prog.theta_of[j.name][1] + c)
        parent = {j.child.body: ji for ji, j in enumerate(s.joints)}
        bi = {b.name: i for i, b in enumerate(s.beams)}

        def ancestors(body: str) -> list[int]:
            out = []
            while body != GROUND:
                ji = parent[body]
                out.append(ji)
                body = s.joints[ji].parent.body
            return out

        def rows_over(zs: list[int]) -> RigidRows:
            at = {z: n for n, z in enumerate(zs)}
            unit = [(at[z], t) for t, z in enumerate(free_z) if z in at]
            node_at: list[list[int]] = []
            node_pt: list[int] = []
            joint_pt: list[int] = []
            ts: list[int] = []
            hs: list[int] = []
            for (beam, i), z0 in prog.node_z.items():
                if z0 not in at:
                    continue
                for ji in ancestors(beam):
                    h0 = int(table.theta0[ji])
                    for c in range(s.joints[ji].dof):
                        if h0 + c in t_of:
                            node_at.append([at[z0] + k for k in range(6)])
                            node_pt.append(int(table.node0[bi[beam]]) + i)
                            joint_pt.append(table.child0 + ji)
                            ts.append(t_of[h0 + c])
                            hs.append(h0 + c)
            return RigidRows(frozen(zs), frozen([u[0] for u in unit]), frozen([u[1] for u in unit]),
                             frozen(node_at).reshape(-1, 6).T.copy(), frozen(node_pt),
                             frozen(joint_pt), frozen(ts), frozen(hs))

        return MechanismProgram(frozen(free_z), tuple(free_coords),
                                rows_over([int(z) for z in support]),
                                rows_over(list(range(prog.n_z))))

    def rigid(self, closure_rows: FloatArray, points: FloatArray, axes: FloatArray,
              z_scale: FloatArray) -> NDArray[np.bool_]:
        """(P,) True where the rank test of :meth:`motions` finds no mechanism, at ``P`` poses.

        The same test, its cheap case made for all poses at once: as many independent
        closure equations as free joint coordinates, by their singular values. False where
        that case does not decide (fewer equations than coordinates, empty rows that are not
        those of the other poses): :meth:`motions` then tells.

        Args:
            closure_rows: (P, n_closure_rows, n_z) the closure equations.
            points: (P, n_points, 3) the poses' points [m].
            axes: (P, 6, n_theta) their joint axes.
            z_scale: (P, n_z) the size of each tree coordinate.
        """
        n_p, m = closure_rows.shape[0], closure_rows.shape[1]
        n_t = self.free_z.size
        if n_t == 0:
            return np.ones(n_p, dtype=bool)
        if m < n_t:
            return np.zeros(n_p, dtype=bool)
        C = closure_rows[:, :, self.closure.rows] @ self.closure.fill_many(points, axes, n_t)
        if not np.all(np.isfinite(C)):
            return np.zeros(n_p, dtype=bool)  # motions() raises the error, naming it
        # rank.scaled_rows pose by pose, the rows it keeps alike at every pose (a planar
        # robot's out-of-plane rows are empty at each)
        Cs, norms, keep = scaled_parts(C, z_scale[:, self.free_z], "mechanism rank test")
        rows = np.flatnonzero(keep[0])
        full = (keep == keep[0]).all(axis=1)
        if rows.size < n_t or not full.any():
            return np.zeros(n_p, dtype=bool)
        at = np.flatnonzero(full)
        sel = np.ix_(at, rows)
        values = np.linalg.svd(Cs[sel] / norms[sel][..., None], compute_uv=False)
        for k, v in zip(at, values, strict=True):
            full[k] = numerical_rank(v.astype(np.float64, copy=False),
                                     what="mechanism rank test") == n_t
        return full

    def motions(self, closure_rows: FloatArray, pose: PoseArrays, z_scale: FloatArray,
                elim: Elimination) -> tuple[FloatArray, FloatArray]:
        """The zero-stiffness motions at this pose: (n_q, r) in q and (n_t, r) in t.

        Args:
            closure_rows: (n_closure_rows, n_z) the closure equations.
            pose: the pose's arrays.
            z_scale: (n_z,) size of each tree coordinate.
            elim: the elimination (its masters are the q coordinates).
        """
        n_t = self.free_z.size
        if closure_rows.shape[0]:
            S = self.closure.fill(pose, n_t)
            C = closure_rows.take(self.closure.rows, 1) @ S
        else:
            C = np.zeros((0, n_t))
        N = null_space(C, z_scale[self.free_z], what="mechanism rank test")
        if N.size == 0:
            return np.zeros((elim.masters.size, 0)), np.zeros((n_t, 0))
        z = self.all.fill(pose, n_t) @ N
        return z[elim.masters], N
