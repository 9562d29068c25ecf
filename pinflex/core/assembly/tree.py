"""The tree map ``x = T_tree z``: the joint tree written as rows (the seed paper's eqs. 7-8).

Tree ``z``: the independent coordinates of the joint tree: beam nodes (except the node a
beam hangs on through its parent joint) and joint coordinates. Along the tree, a child's
displacement at the joint is its parent's plus ``H theta`` (eq. 8, ``H`` = the joint
axes), and rigid offsets ``G`` carry it to the child's reference point (eq. 7,
:func:`pinflex.core.joints.offset_rows`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.joints import offset_rows
from pinflex.core.structure import GROUND, Attachment, Joint, Structure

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


class TreeBuilder:
    """Builds the tree map of a structure, as dense (6, n_z) row blocks per slaved body."""

    def __init__(self, s: Structure, layout: Layout, length: float) -> None:
        self.s = s
        self.layout = layout
        self.beams = {b.name: b for b in s.beams}
        self.rigid = {r.name: r for r in s.rigid}
        parent_joint = {j.child.body: j for j in s.joints}
        self.entry_node = {b.name: b.nearest_node(parent_joint[b.name].child.point)
                           for b in s.beams}
        z_raw: list[int] = []
        z_scale: list[float] = []
        z_joint: list[int] = []
        self.node_z: dict[tuple[str, int], int] = {}
        self.internal_z: dict[str, int] = {}
        for b in s.beams:
            e = self.entry_node[b.name]
            for i in range(b.nodes.shape[0]):
                if i == e:
                    continue
                self.node_z[(b.name, i)] = len(z_raw)
                base = layout.beam_offset[b.name] + 6 * i
                z_raw.extend(range(base, base + 6))
                z_scale.extend([1.0, 1.0, 1.0, length, length, length])
                z_joint.extend([-1] * 6)
            if b.n_internal:
                self.internal_z[b.name] = len(z_raw)
                base = layout.beam_offset[b.name] + 6 * b.nodes.shape[0]
                z_raw.extend(range(base, base + b.n_internal))
                z_scale.extend([1.0] * b.n_internal)
                z_joint.extend([-1] * b.n_internal)
        self.theta_z: dict[str, tuple[list[int], int]] = {}
        for ji, j in enumerate(s.joints):
            cols = list(range(j.dof))
            self.theta_z[j.name] = (cols, len(z_raw))
            base = layout.joint_offset[j.name]
            z_raw.extend(base + c for c in cols)
            rot = np.einsum("ij,ij->j", j.axes[3:], j.axes[3:]) > 0.25 if j.dof else []
            z_scale.extend(length if rot[c] else 1.0 for c in cols)
            z_joint.extend([ji] * len(cols))
        self.n_z = len(z_raw)
        self.z_raw = np.array(z_raw, dtype=np.int64)
        self.z_scale = np.array(z_scale)
        self.z_joint = np.array(z_joint, dtype=np.int64)
        self.entry_rows: dict[str, FloatArray] = {}
        self.body_rows: dict[str, FloatArray] = {}
        for j in s.tree_order():
            self._hang(j)

    def node_rows(self, beam: str, i: int) -> FloatArray:
        """(6, n_z) rows of the displacement of node ``i`` of a beam."""
        if i == self.entry_node[beam]:
            return self.entry_rows[beam]
        out = np.zeros((6, self.n_z))
        z0 = self.node_z[(beam, i)]
        out[:, z0 : z0 + 6] = np.eye(6)
        return out

    def link_rows(self, beam: str) -> FloatArray:
        """(6 m + e, n_z) rows of all raw coordinates of a flexible link."""
        b = self.beams[beam]
        blocks = [self.node_rows(beam, i) for i in range(b.nodes.shape[0])]
        if b.n_internal:
            extra = np.zeros((b.n_internal, self.n_z))
            z0 = self.internal_z[beam]
            extra[:, z0 : z0 + b.n_internal] = np.eye(b.n_internal)
            blocks.append(extra)
        return np.vstack(blocks)

    def port(self, att: Attachment) -> FloatArray:
        """(6, n_z) rows of the 6 displacements of an attachment point."""
        if att.body == GROUND:
            return np.zeros((6, self.n_z))
        if att.body in self.rigid:
            r = self.rigid[att.body]
            return offset_rows(att.point - r.reference, self.body_rows[att.body])
        b = self.beams[att.body]
        i = b.nearest_node(att.point)
        return offset_rows(att.point - b.nodes[i], self.node_rows(b.name, i))

    def _hang(self, j: Joint) -> None:
        p = j.child.point
        # The parent's displacement carried to the child side of the joint (a prismatic
        # joint's two sides are apart by its travel), then the joint's own motion there.
        u = offset_rows(p - j.parent.point, self.port(j.parent))
        cols, z0 = self.theta_z[j.name]
        if cols:
            u[:, z0 : z0 + len(cols)] += j.axes[:, cols]
        child = j.child.body
        if child in self.rigid:
            self.body_rows[child] = offset_rows(self.rigid[child].reference - p, u)
        else:
            b = self.beams[child]
            self.entry_rows[child] = offset_rows(b.nodes[self.entry_node[child]] - p, u)

    def tree(self) -> Tree:
        """The tree map (sparse); filled through a dense array when that is small."""
        if self.layout.n_raw * self.n_z <= 4_000_000:  # how to build it, not how to store it
            return Tree(sp.csr_matrix(self.dense_tree()), self.z_raw, self.z_scale, self.z_joint)
        return self._tree_sparse()

    def dense_tree(self) -> FloatArray:
        """(n_raw, n_z) the tree map as a dense array (for small models)."""
        lay = self.layout
        T = np.zeros((lay.n_raw, self.n_z))
        for name, blk in self.entry_rows.items():
            o = lay.beam_offset[name] + 6 * self.entry_node[name]
            T[o : o + 6] = blk
        for name, blk in self.body_rows.items():
            o = lay.rigid_offset[name]
            T[o : o + 6] = blk
        # Each z coordinate is one raw coordinate (a non-entry node's, an internal or a
        # joint coordinate: rows the blocks above do not write): ones at (z_raw[k], k).
        T[self.z_raw, np.arange(self.n_z)] = 1.0
        return T

    def _tree_sparse(self) -> Tree:
        lay = self.layout
        rows: list[IntArray] = []
        cols: list[IntArray] = []
        vals: list[FloatArray] = []

        def put(base: int, block: FloatArray) -> None:
            r, c = np.nonzero(block)
            rows.append(base + r)
            cols.append(c)
            vals.append(block[r, c])

        for name, blk in self.entry_rows.items():
            put(lay.beam_offset[name] + 6 * self.entry_node[name], blk)
        for name, blk in self.body_rows.items():
            put(lay.rigid_offset[name], blk)
        for (name, i), z0 in self.node_z.items():
            base = lay.beam_offset[name] + 6 * i
            rows.append(base + np.arange(6))
            cols.append(z0 + np.arange(6))
            vals.append(np.ones(6))
        for name, z0 in self.internal_z.items():
            b = self.beams[name]
            rows.append(lay.beam_offset[name] + 6 * b.nodes.shape[0] + np.arange(b.n_internal))
            cols.append(z0 + np.arange(b.n_internal))
            vals.append(np.ones(b.n_internal))
        for j in self.s.joints:
            jc, z0 = self.theta_z[j.name]
            rows.append(lay.joint_offset[j.name] + np.array(jc, dtype=np.int64))
            cols.append(z0 + np.arange(len(jc)))
            vals.append(np.ones(len(jc)))
        T = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(lay.n_raw, self.n_z),
        )
        return Tree(T, self.z_raw, self.z_scale, self.z_joint)
