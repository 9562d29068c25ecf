"""The tree map ``x = T_tree z``: the joint tree written as rows (the seed paper's eqs. 7-8).

Tree ``z``: the independent coordinates of the joint tree: beam nodes (except the node a
beam hangs on through its parent joint) and joint coordinates. Along the tree, a child's
displacement at the joint is its parent's plus ``H theta`` (eq. 8, ``H`` = the joint
axes), and rigid offsets ``G`` carry it to the child's reference point (eq. 7,
:func:`pinflex.core.joints.offset_rows`).

Which z coordinates each body's rows involve depends on the topology only (a
:class:`~pinflex.core.assembly.program.TreeProgram`, part of an assembly plan). Per pose,
:class:`TreeBuilder` applies its offsets to all the bodies of a level of the tree at once,
with the same arithmetic, column by column, as carrying each body's rows along the tree one
joint after the other.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.points import PoseArrays
from pinflex.core.assembly.program import TreeProgram
from pinflex.core.elimination import Elimination
from pinflex.core.joints import offset_columns, offset_rows, offsets
from pinflex.core.structure import GROUND, Attachment, Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Tree:
    """The tree transformation ``x = T z`` and what each z coordinate is.

    Attributes:
        T: (n_raw, n_z) sparse.
        z_raw: (n_z,) raw index that each z coordinate is equal to.
        z_scale: (n_z,) characteristic size (1 for lengths, a robot length for angles).
        z_joint: (n_z,) index in ``structure.joints`` of a joint coordinate, or -1.
    """

    T: sp.csr_matrix
    z_raw: IntArray
    z_scale: FloatArray
    z_joint: IntArray


def tree_blocks(prog: TreeProgram, points: FloatArray, axes: FloatArray) -> FloatArray:
    """Every body's block of rows at a pose, or at each of ``P`` poses (see :class:`TreeBuilder`).

    Leading axes (poses) are kept: one pose's arrays give one pose's ``V``, with the same
    indexing as before poses were batched (no axis of length 1 to carry).

    Args:
        prog: the tree program.
        points: (..., n_points, 3) the gathered points [m].
        axes: (..., 6, n_theta) the joint axes.

    Returns:
        (..., 6, n_v) ``V``: each pose's numbers as if alone.
    """
    lead = points.shape[:-2]
    # gathers along one axis by take: a fifth of fancy indexing's cost on these small arrays
    V = np.empty((*lead, *prog.v_init.shape))
    V[...] = prog.v_init
    for lv in prog.levels:
        D = offsets(points.take(lv.d[0], -2), points.take(lv.d[1], -2)).reshape(*lead, 3, -1, 3)
        U = np.empty((*lead, 6, lv.dst.size))  # d1, d2, d3 per joint: D[..., k, :, :]
        if lv.src.size:
            W = offset_columns(V.take(lv.src, -1), D[..., 0, :, :].take(lv.port_j, -2))
            U[..., lv.port_at] = offset_columns(W, D[..., 1, :, :].take(lv.port_j, -2))
        U[..., lv.theta_at] = axes.take(lv.theta_h, -1)
        V[..., lv.dst] = offset_columns(U, D[..., 2, :, :].take(lv.seg_j, -2))
    return V


def z_scales(prog: TreeProgram, axes: FloatArray, length: FloatArray) -> FloatArray:
    """(P, n_z) each tree coordinate's size at ``P`` poses: 1, or the robot's length for an angle.

    Args:
        prog: the tree program.
        axes: (P, 6, n_theta) each pose's joint axes.
        length: (P,) the robot's length at each pose [m].
    """
    n = axes.shape[0]
    z_scale = np.ones((n, prog.n_z))
    z_scale[:, prog.node_rot] = length[:, None]
    rot = np.einsum("pij,pij->pj", axes[:, 3:], axes[:, 3:]) > 0.25  # a rotation's column
    at, col = np.nonzero(rot)
    z_scale[at, prog.theta_z[col]] = length[at]
    return z_scale


class TreeBuilder:
    """The tree map of a structure at its pose: every body's rows, compact (see module).

    Made from a pose (``TreeBuilder(s, layout, prog, pose, length)``) or from the arrays
    :func:`tree_blocks` and :func:`z_scales` computed for many poses at once
    (:meth:`of_arrays`).

    Attributes:
        V: (6, n_v) every body's block of rows (columns as the program says).
        z_scale: (n_z,) 1 for a length, the robot's length for an angle.
    """

    def __init__(self, s: Structure, layout: Layout, prog: TreeProgram, pose: PoseArrays,
                 length: float) -> None:
        self._bind(s, layout, prog, tree_blocks(prog, pose.points, pose.axes),
                   z_scales(prog, pose.axes[None], np.array([length]))[0])

    @classmethod
    def of_arrays(cls, s: Structure, layout: Layout, prog: TreeProgram, V: FloatArray,
                  z_scale: FloatArray) -> TreeBuilder:
        """The builder of ``s`` with its ``V`` (6, n_v) and ``z_scale`` (n_z,) already computed."""
        self = cls.__new__(cls)
        self._bind(s, layout, prog, V, z_scale)
        return self

    def _bind(self, s: Structure, layout: Layout, prog: TreeProgram, V: FloatArray,
              z_scale: FloatArray) -> None:
        self.s = s
        self.layout = layout
        self.prog = prog
        self.beams = {b.name: b for b in s.beams}
        self.rigid = {r.name: r for r in s.rigid}
        self.n_z = prog.n_z
        self.z_raw = prog.z_raw
        self.z_joint = prog.z_joint
        self.node_z = prog.node_z
        self.internal_z = prog.internal_z
        self.theta_z = prog.theta_of
        self.entry_node = prog.entry_node
        self.z_scale = z_scale
        self.V = V

    def block_rows(self, body: str) -> FloatArray:
        """(6, n_z) rows of a body's displacement at its reference (a beam: its entry node)."""
        out = np.zeros((6, self.n_z))
        if body != GROUND:
            cols = self.prog.block_cols(body)
            out[:, self.prog.v_z[cols]] = self.V[:, cols]
        return out

    def node_rows(self, beam: str, i: int) -> FloatArray:
        """(6, n_z) rows of the displacement of node ``i`` of a beam."""
        if i == self.entry_node[beam]:
            return self.block_rows(beam)
        out = np.zeros((6, self.n_z))
        z0 = self.node_z[(beam, i)]
        out[:, z0 : z0 + 6] = np.eye(6)
        return out

    def port(self, att: Attachment) -> FloatArray:
        """(6, n_z) rows of the 6 displacements of an attachment point."""
        if att.body == GROUND:
            return np.zeros((6, self.n_z))
        if att.body in self.rigid:
            r = self.rigid[att.body]
            return offset_rows(att.point - r.reference, self.block_rows(att.body))
        b = self.beams[att.body]
        i = b.nearest_node(att.point)
        return offset_rows(att.point - b.nodes[i], self.node_rows(b.name, i))

    def tree(self) -> Tree:
        """The tree map (sparse); filled through a dense array when that is small."""
        if self.layout.n_raw * self.n_z <= 4_000_000:  # how to build it, not how to store it
            T = sp.csr_matrix(self.dense_tree())
        else:
            p = self.prog
            vals = self.V[:, p.blk_v]
            nz = vals != 0.0
            rows = np.concatenate([p.blk_rows[nz], p.z_raw])
            cols = np.concatenate([p.blk_z[nz], np.arange(self.n_z)])
            data = np.concatenate([vals[nz], np.ones(self.n_z)])
            T = sp.csr_matrix((data, (rows, cols)), shape=(self.layout.n_raw, self.n_z))
        return Tree(T, self.z_raw, self.z_scale, self.z_joint)

    def dense_map(self, elim: Elimination) -> FloatArray:
        """(n_raw, n_q) ``elim.apply(self.dense_tree())``, the same numbers: raw = T q.

        Without the (n_raw, n_z) tree map: each entry goes to its master's column, and the
        rows that involve a slave take ``S X`` (``S``: their slave columns).
        """
        prog, n_raw = self.prog, self.layout.n_raw
        m, sl = elim.masters, elim.slaves
        n_q = m.size
        pos = np.full(prog.n_z, -1, dtype=np.int64)
        pos[m] = np.arange(n_q)
        T = np.zeros((n_raw, n_q))
        T[prog.z_raw[m], np.arange(n_q)] = 1.0
        vals = self.V.take(prog.blk_v, -1)
        q = pos[prog.blk_z]
        master = q >= 0
        T[prog.blk_rows[master], q[master]] = vals[master]
        if sl.size:
            pos[sl] = np.arange(sl.size)
            slave = ~master & (vals != 0.0)  # an entry zero adds nothing
            rows = np.concatenate([prog.z_raw[sl], prog.blk_rows[slave]])
            cols = np.concatenate([np.arange(sl.size), pos[prog.blk_z[slave]]])
            data = np.concatenate([np.ones(sl.size), vals[slave]])
            hit_at = np.zeros(n_raw, dtype=bool)  # the rows hit, sorted, without np.unique
            hit_at[rows] = True
            hit = hit_at.nonzero()[0]
            S = np.zeros((hit.size, sl.size))
            S[np.cumsum(hit_at)[rows] - 1, cols] = data  # each row's place in hit
            if hit.size == n_raw:
                T += S @ elim.X
            else:
                T[hit, :] += S @ elim.X
        return T

    def raw_rows(self, elim: Elimination, Q: FloatArray, rows: IntArray) -> FloatArray:
        """(n, k) raw displacements at ``rows`` of q-vectors: ``dense_map(elim)[rows] @ Q``.

        Without the dense map: the tree coordinates ``z = [Q; X Q]`` (masters, then
        slaves), then each row asked: a tree coordinate, or its block's columns of ``V``
        times theirs (the tree map's rows). The error bounds and a map's mode tracking take
        a few rows of every pose's modes; the dense map (n_raw, n) of the 6-UPS was 298 KB
        a pose. Equal to ``dense_map(elim)[rows] @ Q`` to rounding (the sums are taken in
        another order; tests/test_assembly_plan.py).

        Args:
            elim: the pose's elimination (masters, slaves, ``X``).
            Q: (n_q, k) vectors in q.
            rows: (n,) raw rows, as numpy indexes ``T`` with them (any order, repeats).
        """
        prog = self.prog
        pick = prog.pick(self.layout.n_raw, rows)
        k = Q.shape[1]
        Z = np.empty((prog.n_z + 1, k))  # the last: the zero column's pad
        Z[-1] = 0.0
        Z[elim.masters] = Q
        if elim.slaves.size:
            Z[elim.slaves] = elim.X @ Q
        out = np.zeros((pick.n, k))
        out[pick.z_out] = Z.take(pick.z_of, 0)
        if pick.starts.size:
            terms = self.V.take(pick.v_cols, 1)[:, :, None] * Z.take(pick.v_z, 0)  # (6, c, k)
            blocks = np.add.reduceat(terms, pick.starts, axis=1)  # (6, n_blocks, k)
            out[pick.b_out] = blocks[pick.b_row, pick.b_block]
        return out if pick.repeat is None else out[pick.repeat]

    def dense_tree(self) -> FloatArray:
        """(n_raw, n_z) the tree map as a dense array (for small models)."""
        T = np.zeros((self.layout.n_raw, self.n_z))
        p = self.prog
        T[p.blk_rows, p.blk_z] = self.V[:, p.blk_v]
        # Each z coordinate is one raw coordinate (a non-entry node's, an internal or a
        # joint coordinate: rows the blocks above do not write): ones at (z_raw[k], k).
        T[self.z_raw, np.arange(self.n_z)] = 1.0
        return T
