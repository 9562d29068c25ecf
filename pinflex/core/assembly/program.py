"""The z layout of a structure and the program that fills its tree map (topology only).

Which z coordinates each body's rows involve depends on the topology only: the
:class:`TreeProgram` (part of an :class:`~pinflex.core.assembly.plan.AssemblyPlan`) lays
them out once, each body's 6 rows as a compact block of columns, and lists the offsets to
apply, level by level of the tree; :class:`~pinflex.core.assembly.tree.TreeBuilder`
applies them per pose.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.points import PointTable
from pinflex.core.structure import GROUND, Structure

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Level:
    """The joints of one level of the tree, carried at once (see :class:`TreeProgram`).

    The blocks written (``dst``) are the level's child bodies, side by side; each is its
    parent's port columns (gathered from ``src``, offset by ``d1`` then ``d2``) followed
    by its joint's own columns (axes ``theta_h``), the whole offset by ``d3``. ``d``:
    (2, 3 n_joints) rows of the point table of ``d1``, ``d2``, ``d3`` of every joint, side by
    side: ``d = p[d[0]] - p[d[1]]``.
    """

    src: IntArray
    port_at: IntArray
    port_j: IntArray
    theta_at: IntArray
    theta_h: IntArray
    seg_j: IntArray
    dst: IntArray
    d: IntArray


def frozen(x: Any, dtype: Any = np.int64) -> NDArray[Any]:
    """A read-only copy of ``x`` as an array of ``dtype`` (None: its own)."""
    a = np.array(x, dtype=dtype)
    a.flags.writeable = False
    return a


PICKS_KEPT = 8
"""Row sets a :class:`TreeProgram` keeps the :class:`RowPick` of (the error bounds' and the
mode tracking's: two for a robot)."""


@dataclass(frozen=True)
class RowPick:
    """Where some raw rows of ``T_tree z`` come from (``TreeBuilder.raw_rows``).

    A raw row is a tree coordinate itself, or one of the 6 rows of a body's block (its
    entry node or reference point), the sum of the block's columns of ``V`` times their z
    coordinates; a raw row that is neither is zero (as in the tree map).

    Attributes:
        n: number of distinct rows asked.
        z_out: positions (among the distinct rows) of those that are tree coordinates.
        z_of: their z coordinates.
        v_cols: columns of ``V`` of the blocks that hold a row asked, block after block.
        v_z: the z coordinate of each (``n_z``: the zero column's pad).
        starts: where each of those blocks starts in ``v_cols``.
        b_out: positions (among the distinct rows) of the block rows.
        b_row: their row in the block (0-5).
        b_block: their block (index into ``starts``).
        repeat: where a row asked twice or more is, each row asked's position among the
            distinct rows (None: each row asked once).
    """

    n: int
    z_out: IntArray
    z_of: IntArray
    v_cols: IntArray
    v_z: IntArray
    starts: IntArray
    b_out: IntArray
    b_row: IntArray
    b_block: IntArray
    repeat: IntArray | None = None

    @staticmethod
    def of(prog: TreeProgram, n_raw: int, rows: IntArray) -> RowPick:
        """The pick of ``rows`` from ``prog``'s tree map of ``n_raw`` rows.

        Rows as numpy indexes them: negative ones from the end, any order, repeated or
        not, or a mask of ``n_raw``; one beyond ``n_raw`` raises IndexError.
        """
        rows = np.arange(n_raw)[rows]
        where = np.full(n_raw, -1, dtype=np.int64)
        where[rows] = np.arange(rows.size)
        repeat = None
        if np.count_nonzero(where >= 0) < rows.size:  # a row asked twice: each taken once
            rows, repeat = np.unique(rows, return_inverse=True)
            where[rows] = np.arange(rows.size)
        zo = where[prog.z_raw]
        z_of = np.flatnonzero(zo >= 0)
        bo = where[prog.blk_rows]  # (6, n_bc): a block's columns are side by side
        cols = np.flatnonzero((bo >= 0).any(axis=0))
        first = prog.blk_rows[0, cols]  # each block's first raw row: its own
        starts = np.flatnonzero(np.diff(first, prepend=-1))  # none if no block is asked
        out6 = bo[:, cols[starts]]  # (6, n_blocks)
        b_row, b_block = (out6 >= 0).nonzero()
        return RowPick(int(rows.size), frozen(zo[z_of]), frozen(z_of),
                       frozen(prog.blk_v[cols]), frozen(prog.v_z[prog.blk_v[cols]]),
                       frozen(starts), frozen(out6[b_row, b_block]), frozen(b_row),
                       frozen(b_block), None if repeat is None else frozen(repeat))


@dataclass(frozen=True)
class TreeProgram:
    """The z layout and how to fill the tree map, decided by the topology alone.

    Every body's 6 rows are a block of columns of one (6, n_v) array ``V``: its support.
    Identity sources (a beam node that is a z coordinate itself, where a child hangs or a
    closure is attached) are columns of ``V`` too, filled before the levels.

    Attributes:
        n_z: number of tree coordinates.
        z_raw: (n_z,) raw index each z coordinate equals.
        z_joint: (n_z,) joint index of a joint coordinate, or -1.
        node_rot: z indices of node rotations (scaled by the robot's length).
        theta_z: (n_theta,) z index of each joint coordinate (stacked-axes order).
        node_z: z index of the first coordinate of each (beam, non-entry node).
        internal_z: z index of the first internal coordinate of each reduced beam.
        theta_of: joint name -> (its columns, z index of the first).
        entry_node: beam -> the node it hangs on through its parent joint.
        v_z: (n_v,) z column of each column of ``V`` (``n_z`` for ``zero``).
        v_init: (6, n_v) ``V`` before the levels (identity sources).
        zero: a column of ``V`` that stays zero (to pad blocks of different sizes).
        levels: in tree order.
        block: body -> (first column in ``V``, number of columns).
        ident: (beam, node) -> first column of its identity source in ``V``.
        blk_rows: (6, n_bc) raw row of each block entry (for the dense map).
        blk_z: (6, n_bc) its z column.
        blk_v: (n_bc,) its column of ``V``.
        picks: raw rows asked of
            :meth:`~pinflex.core.assembly.tree.TreeBuilder.raw_rows` (their bytes) -> where
            they come from, kept for the program's poses.
    """

    n_z: int
    z_raw: IntArray
    z_joint: IntArray
    node_rot: IntArray
    theta_z: IntArray
    node_z: Mapping[tuple[str, int], int]
    internal_z: Mapping[str, int]
    theta_of: Mapping[str, tuple[list[int], int]]
    entry_node: Mapping[str, int]
    v_z: IntArray
    v_init: FloatArray
    zero: int
    levels: tuple[Level, ...]
    block: Mapping[str, tuple[int, int]]
    ident: Mapping[tuple[str, int], int]
    blk_rows: IntArray
    blk_z: IntArray
    blk_v: IntArray
    picks: dict[bytes, RowPick] = field(default_factory=dict, repr=False, compare=False)

    def pick(self, n_raw: int, rows: IntArray) -> RowPick:
        """Where raw ``rows`` come from (made once per rows asked, then kept in :attr:`picks`).

        Args:
            n_raw: number of raw coordinates.
            rows: (n,) the raw rows (:meth:`RowPick.of`).
        """
        rows = np.asarray(rows)
        if rows.dtype != np.int64:  # a mask, another integer type: the key is int64 bytes
            rows = np.arange(n_raw)[rows]
        key = rows.tobytes()
        got = self.picks.get(key)
        if got is None:
            if len(self.picks) >= PICKS_KEPT:
                self.picks.clear()
            got = self.picks[key] = RowPick.of(self, n_raw, rows)
        return got

    def block_cols(self, body: str) -> IntArray:
        """Columns of ``V`` of a body's block (empty for the ground)."""
        if body == GROUND:
            return frozen([])
        v0, k = self.block[body]
        return np.arange(v0, v0 + k)

    @staticmethod
    def of(s: Structure, layout: Layout, table: PointTable, entry: Mapping[str, int],
           port_node: Mapping[int, int], ident_needed: list[tuple[str, int]]) -> TreeProgram:
        """Lay out ``s``'s tree coordinates and the program that fills its tree map.

        Args:
            s: the structure (validated).
            layout: its raw layout.
            table: its point table.
            entry: beam -> entry node.
            port_node: joint index -> node of its parent beam it is attached to.
            ident_needed: beam nodes (not entry nodes) closures are attached to.
        """
        beams = {b.name: b for b in s.beams}
        bi = {b.name: i for i, b in enumerate(s.beams)}
        ri = {r.name: table.ref0 + i for i, r in enumerate(s.rigid)}

        def node_row(beam: str, i: int) -> int:
            return int(table.node0[bi[beam]]) + i

        def ref_row(body: str) -> int:
            return node_row(body, entry[body]) if body in beams else ri[body]

        z_raw: list[int] = []
        z_joint: list[int] = []
        node_rot: list[int] = []
        node_z: dict[tuple[str, int], int] = {}
        internal_z: dict[str, int] = {}
        for b in s.beams:
            for i in range(b.nodes.shape[0]):
                if i == entry[b.name]:
                    continue
                node_z[(b.name, i)] = len(z_raw)
                node_rot.extend(range(len(z_raw) + 3, len(z_raw) + 6))
                base = layout.beam_offset[b.name] + 6 * i
                z_raw.extend(range(base, base + 6))
                z_joint.extend([-1] * 6)
            if b.n_internal:
                internal_z[b.name] = len(z_raw)
                base = layout.beam_offset[b.name] + 6 * b.nodes.shape[0]
                z_raw.extend(range(base, base + b.n_internal))
                z_joint.extend([-1] * b.n_internal)
        theta_of: dict[str, tuple[list[int], int]] = {}
        for ji, j in enumerate(s.joints):
            theta_of[j.name] = (list(range(j.dof)), len(z_raw))
            z_raw.extend(layout.joint_offset[j.name] + c for c in range(j.dof))
            z_joint.extend([ji] * j.dof)
        theta_z = [z for j in s.joints for z in range(theta_of[j.name][1],
                                                      theta_of[j.name][1] + j.dof)]
        v_z: list[int] = []
        ident: dict[tuple[str, int], int] = {}

        def identity(beam: str, i: int) -> list[int]:
            if (beam, i) not in ident:
                ident[(beam, i)] = len(v_z)
                v_z.extend(range(node_z[(beam, i)], node_z[(beam, i)] + 6))
            return list(range(ident[(beam, i)], ident[(beam, i)] + 6))

        for key in ident_needed:
            identity(*key)
        order = s.tree_order()
        level: dict[str, int] = {GROUND: -1}
        block: dict[str, tuple[int, int]] = {}
        plan: list[tuple[int, int, list[int], tuple[int, int], list[int]]] = []
        jindex = {j.name: ji for ji, j in enumerate(s.joints)}
        for j in order:
            ji = jindex[j.name]
            par, child = j.parent.body, j.child.body
            if par == GROUND:
                src, lv, d1 = [], 0, (table.child0 + ji,) * 2
            elif par in beams and port_node[ji] != entry[par]:
                src, lv = identity(par, port_node[ji]), 0
                d1 = (table.parent0 + ji, node_row(par, port_node[ji]))
            else:
                v0, k = block[par]
                src, lv = list(range(v0, v0 + k)), level[par] + 1
                d1 = (table.parent0 + ji, ref_row(par))
            level[child] = lv
            block[child] = (len(v_z), len(src) + j.dof)
            z0 = theta_of[j.name][1]
            v_z.extend([v_z[c] for c in src] + list(range(z0, z0 + j.dof)))
            plan.append((lv, ji, src, d1, list(range(j.dof))))
        levels = []
        for lv in range(max((p[0] for p in plan), default=-1) + 1):
            src_l: list[int] = []
            port_at: list[int] = []
            port_j: list[int] = []
            th_at: list[int] = []
            th_h: list[int] = []
            seg_j: list[int] = []
            dst: list[int] = []
            d1s: list[tuple[int, int]] = []
            d2s: list[tuple[int, int]] = []
            d3s: list[tuple[int, int]] = []
            for n, (_, ji, src, d1, cols) in enumerate(p for p in plan if p[0] == lv):
                j = s.joints[ji]
                v0, k = block[j.child.body]
                at = len(dst)
                src_l += src
                port_at += range(at, at + len(src))
                port_j += [n] * len(src)
                th_at += range(at + len(src), at + k)
                th_h += [int(table.theta0[ji]) + c for c in cols]
                seg_j += [n] * k
                dst += range(v0, v0 + k)
                d1s.append(d1)
                d2s.append((table.child0 + ji, table.parent0 + ji))
                d3s.append((ref_row(j.child.body), table.child0 + ji))
            levels.append(Level(frozen(src_l), frozen(port_at), frozen(port_j), frozen(th_at),
                                frozen(th_h), frozen(seg_j), frozen(dst), _ints2(d1s + d2s + d3s)))
        zero = len(v_z)  # a column of zeros (z: the pad index n_z), to pad blocks with
        v_z.append(len(z_raw))
        v_init = np.zeros((6, len(v_z)))
        for v in ident.values():
            v_init[:, v : v + 6] = np.eye(6)
        v_init.flags.writeable = False
        blk_rows: list[list[int]] = []
        blk_v: list[int] = []
        for body, (v0, k) in block.items():
            o = (layout.beam_offset[body] + 6 * entry[body] if body in beams
                 else layout.rigid_offset[body])
            blk_rows += [list(range(o, o + 6))] * k
            blk_v += range(v0, v0 + k)
        vz = frozen(v_z)
        b_rows = np.array(blk_rows, dtype=np.int64).reshape(-1, 6).T.copy()
        b_z = np.broadcast_to(vz[frozen(blk_v)], b_rows.shape).copy()
        b_rows.flags.writeable = b_z.flags.writeable = False
        return TreeProgram(
            n_z=len(z_raw), z_raw=frozen(z_raw), z_joint=frozen(z_joint),
            node_rot=frozen(node_rot), theta_z=frozen(theta_z), node_z=node_z,
            internal_z=internal_z, theta_of=theta_of, entry_node=dict(entry), v_z=vz,
            v_init=v_init, zero=zero, levels=tuple(levels), block=block, ident=ident,
            blk_rows=b_rows, blk_z=b_z, blk_v=frozen(blk_v),
        )


def _ints2(pairs: list[tuple[int, int]]) -> IntArray:
    a = np.array(pairs, dtype=np.int64).reshape(-1, 2).T.copy()
    a.flags.writeable = False
    return a
