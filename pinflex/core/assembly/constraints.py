"""The equations ``C z = 0`` eliminated from the tree coordinates, over an assembly plan.

* Loop closures (eqs. 7-8 at both attachments): ``port(a) - port(b) = 0``, 6 rows for a
  weld, the 3 translations for a ball.
* With the ``condensed`` formulation, the strain-energy rows of
  :mod:`pinflex.core.condensation` (``H_i^T f_i = 0`` at each passive joint next to a link).

Which columns each row can involve and where it goes is the topology's business
(:class:`ClosureProgram`, :class:`CondensationProgram`); the numbers are the pose's, with
the same arithmetic as :meth:`TreeBuilder.port <pinflex.core.assembly.tree.TreeBuilder.port>`
(closures; :func:`pinflex.core.assembly.assemble.closure_rows` is the plain version the
tests compare with) and, for the condensation rows, ``H_i^T K_i[6i : 6i + 6] x_link``
with ``H_i = rigid_offset(node_i - joint point) @ axes``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly.links import BeamMatrices
from pinflex.core.assembly.points import PointTable, PoseArrays
from pinflex.core.assembly.program import TreeProgram, frozen
from pinflex.core.assembly.tree import TreeBuilder
from pinflex.core.joints import offset_columns, offsets, rigid_offset
from pinflex.core.storage import dense
from pinflex.core.structure import GROUND, Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class ClosureProgram:
    """Where the loop-closure rows come from and go.

    Attributes:
        n_rows: number of closure equations (6 per weld, 3 per ball).
        src: columns of the tree's ``V`` gathered (every attachment's body rows).
        d: (2, n_sides) point rows: side offset ``p[0] - p[1]`` (attachment - body point).
        side: (n_src,) side of each gathered column.
        rows_a, z_a, k_a, at_a: each ``a``-side entry: its row of C, its z column, its
            component (0-5) and its gathered column.
        rows_b, z_b, k_b, at_b: the same for the ``b`` sides (subtracted).
        support: sorted z columns any closure row involves.
    """

    n_rows: int
    src: IntArray
    d: IntArray
    side: IntArray
    rows_a: IntArray
    z_a: IntArray
    k_a: IntArray
    at_a: IntArray
    rows_b: IntArray
    z_b: IntArray
    k_b: IntArray
    at_b: IntArray
    support: IntArray

    @staticmethod
    def of(s: Structure, table: PointTable, prog: TreeProgram,
           closure_node: Mapping[tuple[int, int], int]) -> ClosureProgram:
        """The program of ``s``'s closures.

        Args:
            s: the structure.
            table: its point table.
            prog: its tree program.
            closure_node: (closure, side 0/1) -> node of the beam it is attached to.
        """
        beams = {b.name: i for i, b in enumerate(s.beams)}
        refs = {r.name: table.ref0 + i for i, r in enumerate(s.rigid)}
        src: list[int] = []
        d: list[tuple[int, int]] = []
        side: list[int] = []
        ent: tuple[list[list[int]], list[list[int]]] = ([[], [], [], []], [[], [], [], []])
        row0 = 0
        for ci, c in enumerate(s.closures):
            nr = 6 if c.kind == "6d" else 3
            for si, (att, prow) in enumerate(((c.a, table.closure_a0 + ci),
                                              (c.b, table.closure_b0 + ci))):
                if att.body == GROUND:
                    continue
                if att.body in beams:
                    i = closure_node[(ci, si)]
                    pt = int(table.node0[beams[att.body]]) + i
                    if i == prog.entry_node[att.body]:
                        cols = prog.block_cols(att.body).tolist()
                    else:
                        v = prog.ident[(att.body, i)]
                        cols = list(range(v, v + 6))
                else:
                    pt, cols = refs[att.body], prog.block_cols(att.body).tolist()
                e = ent[si]
                for n, v in enumerate(cols):
                    for k in range(nr):
                        e[0].append(row0 + k)
                        e[1].append(int(prog.v_z[v]))
                        e[2].append(k)
                        e[3].append(len(src) + n)
                side += [len(d)] * len(cols)
                src += cols
                d.append((prow, pt))
            row0 += nr
        (ra, za, ka, aa), (rb, zb, kb, ab) = ent
        return ClosureProgram(
            n_rows=row0, src=frozen(src), d=frozen(d).reshape(-1, 2).T.copy(), side=frozen(side),
            rows_a=frozen(ra), z_a=frozen(za), k_a=frozen(ka), at_a=frozen(aa),
            rows_b=frozen(rb), z_b=frozen(zb), k_b=frozen(kb), at_b=frozen(ab),
            support=frozen(sorted(set(za) | set(zb))),
        )

    def rows(self, tree: TreeBuilder, pose: PoseArrays) -> FloatArray:
        """(n_rows, n_z) the closure equations at this pose."""
        return self.rows_of(tree.V, pose.points, tree.n_z)

    def rows_of(self, V: FloatArray, points: FloatArray, n_z: int) -> FloatArray:
        """(..., n_rows, n_z) the closure equations at a pose, or at each of ``P`` poses.

        Args:
            V: (..., 6, n_v) the tree blocks
                (:func:`~pinflex.core.assembly.tree.tree_blocks`).
            points: (..., n_points, 3) the gathered points [m].
            n_z: number of tree coordinates.
        """
        C = np.zeros((*V.shape[:-2], self.n_rows, n_z))
        if self.src.size:
            P = points
            d = offsets(P.take(self.d[0], -2), P.take(self.d[1], -2)).take(self.side, -2)
            W = offset_columns(V.take(self.src, -1), d)
            C[..., self.rows_a, self.z_a] = W[..., self.k_a, self.at_a]
            C[..., self.rows_b, self.z_b] -= W[..., self.k_b, self.at_b]
        return C


@dataclass(frozen=True)
class CondensationProgram:
    """The ``condensed`` formulation's rows: one block per passive joint next to a link.

    Attributes:
        targets: (joint index, beam name, node of the beam at the joint) per block.
        link: beam -> (raw rows, z columns) of the ones of its rows of the tree map, and
            (the first raw row of its entry node, z columns (k,), columns of ``V`` (k,))
            of its entry block.
    """

    targets: tuple[tuple[int, str, int], ...]
    link: Mapping[str, tuple[IntArray, IntArray, int, IntArray, IntArray]]

    @staticmethod
    def of(s: Structure, prog: TreeProgram, targets: list[tuple[int, str, int]]
           ) -> CondensationProgram:
        """The program of ``s``'s condensation rows for these targets."""
        beams = {b.name: b for b in s.beams}
        link = {}
        for name in dict.fromkeys(t[1] for t in targets):
            b = beams[name]
            e = prog.entry_node[name]
            one_r = [6 * i + k for i in range(b.nodes.shape[0]) if i != e for k in range(6)]
            one_z = [prog.node_z[(name, i)] + k for i in range(b.nodes.shape[0]) if i != e
                     for k in range(6)]
            if b.n_internal:
                m6 = 6 * b.nodes.shape[0]
                one_r += range(m6, m6 + b.n_internal)
                one_z += range(prog.internal_z[name], prog.internal_z[name] + b.n_internal)
            cols = prog.block_cols(name)
            link[name] = (frozen(one_r), frozen(one_z), 6 * e, frozen(prog.v_z[cols]), cols)
        return CondensationProgram(tuple(targets), link)

    def rows(self, s: Structure, tree: TreeBuilder, mats: dict[str, BeamMatrices]
             ) -> list[FloatArray]:
        """One (dof_j, n_z) block per condensed joint (see :mod:`pinflex.core.condensation`).

        The link's rows ``K_i[6i : 6i + 6] x_link`` are mapped to the tree coordinates
        column by column (the link's own node coordinates are ones of the tree map, its
        entry node is ``V`` times its parent's), never through a (link DOFs, n_z) map:
        with a finely meshed link that map alone was 1.1 GB (the five-bar with 1000
        elements per link).

        Each block is divided by the size of ``H_i^T K_i[6i : 6i + 6]`` (the joint's
        stiffness rows before the map): the same equations, in the units of the closure
        rows. They are eliminated together, whose rank test and round-off clearing compare
        every row with the largest (:func:`pinflex.core.rank.scaled_rows`); unscaled, a
        fine mesh's stiffness (2.5e15 at 1000 elements per link) made the closure rows
        look empty, and they were dropped.
        """
        out = []
        beams = tree.beams
        for ji, name, i in self.targets:
            one_r, one_z, e, blk_z, cols = self.link[name]
            Kr = dense(mats[name].K[6 * i : 6 * i + 6])  # (6, link DOFs)
            j = s.joints[ji]
            Hi = rigid_offset(beams[name].nodes[i] - j.child.point) @ j.axes
            HK = Hi.T @ Kr
            f = np.zeros((HK.shape[0], tree.n_z))
            f[:, one_z] = HK[:, one_r]
            f[:, blk_z] += HK[:, e : e + 6] @ tree.V[:, cols]
            size = float(np.abs(HK).max(initial=0.0))
            out.append(f / size if size > 0.0 else f)
        return out
