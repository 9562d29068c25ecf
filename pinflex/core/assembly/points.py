"""A pose's numbers gathered into arrays, and where each one is (:class:`PointTable`).

Per pose, the points of a structure (beam nodes, rigid references, joint and closure
attachment points), its joint axes and joint stiffnesses are gathered once into a few
arrays (:class:`PoseArrays`); the pose-independent :class:`PointTable` says which row is
which, so that the assembly works on index arrays instead of looking objects up.

The geometric choices of the assembly (the node of a beam nearest to a point: a beam's
entry node, the node a joint or a closure is attached to) are made here, vectorised
(:meth:`PointTable.picks`), with the rule of :meth:`~pinflex.core.structure.Beam.nearest_node`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pinflex.core.structure import Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class PoseArrays:
    """The numbers of one pose, gathered.

    Attributes:
        points: (n_points, 3) [m], rows as :class:`PointTable` says.
        axes: (6, n_theta) every joint's axes side by side (joint order).
        stiffness: (n_theta,) every joint coordinate's stiffness, in the same order.
    """

    points: FloatArray
    axes: FloatArray
    stiffness: FloatArray


def _rows(pts: list[FloatArray]) -> FloatArray:
    return np.array(pts, dtype=float).reshape(-1, 3)


@dataclass(frozen=True)
class PointTable:
    """Which row of :attr:`PoseArrays.points` is which point (pose-independent).

    Rows: every beam's nodes (beam order), rigid references, joint child points, joint
    parent points, closure ``a`` points, closure ``b`` points.

    Attributes:
        node0: (n_beams,) row of node 0 of each beam.
        ref0: row of the first rigid reference.
        child0: row of the first joint child point.
        parent0: row of the first joint parent point.
        closure_a0: row of the first closure ``a`` point.
        closure_b0: row of the first closure ``b`` point.
        theta0: (n_joints,) column of each joint's first coordinate in ``axes``.
        pick_nodes: rows of the candidate nodes of every pick, pick after pick.
        pick_points: row of the point each candidate is compared with.
        pick_start: (n_picks,) first candidate of each pick.
        pick_of: (n_candidates,) pick of each candidate.
        pick_what: (n_picks,) what each pick is, for messages.
    """

    node0: IntArray
    ref0: int
    child0: int
    parent0: int
    closure_a0: int
    closure_b0: int
    theta0: IntArray
    pick_nodes: IntArray
    pick_points: IntArray
    pick_start: IntArray
    pick_of: IntArray
    pick_what: tuple[str, ...]

    @staticmethod
    def of(s: Structure) -> PointTable:
        """The table of ``s`` and its picks.

        The picks: each beam's entry node (nearest to its parent joint's child point), then
        each attachment on a beam (joint parents, closures).
        """
        sizes = [b.nodes.shape[0] for b in s.beams]
        node0 = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        ref0 = int(node0[-1])
        child0 = ref0 + len(s.rigid)
        parent0 = child0 + len(s.joints)
        ca0 = parent0 + len(s.joints)
        cb0 = ca0 + len(s.closures)
        dof = [j.dof for j in s.joints]
        theta0 = np.concatenate([[0], np.cumsum(dof)])[:-1].astype(np.int64)
        bi = {b.name: i for i, b in enumerate(s.beams)}
        parent = {j.child.body: ji for ji, j in enumerate(s.joints)}
        picks: list[tuple[int, int, str]] = []  # (beam, point row, what)
        for b in s.beams:
            picks.append((bi[b.name], child0 + parent[b.name], f"link {b.name!r}: entry node"))
        for ji, j in enumerate(s.joints):
            if j.parent.body in bi:
                picks.append((bi[j.parent.body], parent0 + ji,
                              f"joint {j.name!r}: node of link {j.parent.body!r}"))
        for ci, c in enumerate(s.closures):
            for att, row in ((c.a, ca0 + ci), (c.b, cb0 + ci)):
                if att.body in bi:
                    picks.append((bi[att.body], row,
                                  f"closure {c.name!r}: node of link {att.body!r}"))
        nodes = [np.arange(node0[b], node0[b + 1]) for b, _, _ in picks]
        count = np.array([n.size for n in nodes], dtype=np.int64)
        start = np.concatenate([[0], np.cumsum(count)])[:-1].astype(np.int64)
        return PointTable(
            node0=node0[:-1], ref0=ref0, child0=child0, parent0=parent0, closure_a0=ca0,
            closure_b0=cb0, theta0=theta0,
            pick_nodes=np.concatenate(nodes).astype(np.int64) if nodes else _EMPTY,
            pick_points=np.repeat([p for _, p, _ in picks], count).astype(np.int64),
            pick_start=start, pick_of=np.repeat(np.arange(len(picks)), count).astype(np.int64),
            pick_what=tuple(w for _, _, w in picks),
        )

    @staticmethod
    def gather(s: Structure) -> PoseArrays:
        """The points, axes and stiffnesses of ``s`` in table order."""
        pts = [b.nodes for b in s.beams]
        pts.append(_rows([r.reference for r in s.rigid] + [j.child.point for j in s.joints]
                         + [j.parent.point for j in s.joints] + [c.a.point for c in s.closures]
                         + [c.b.point for c in s.closures]))
        if s.joints:
            axes = np.concatenate([j.axes for j in s.joints], axis=1)
            k = np.concatenate([j.stiffness for j in s.joints])
        else:
            axes, k = np.zeros((6, 0)), np.zeros(0)
        return PoseArrays(np.concatenate(pts), axes, k)

    def length(self, pose: PoseArrays) -> float:
        """Size of the robot [m]: the diagonal of the box around its nodes and joints."""
        P = pose.points
        if self.ref0 == 0 and self.parent0 == self.child0:
            return 1e-3
        allp = np.concatenate([P[: self.ref0], P[self.child0 : self.parent0]])
        return max(float(np.linalg.norm(allp.max(0) - allp.min(0))), 1e-3)

    def picks(self, points: FloatArray) -> IntArray:
        """(n_picks,) the chosen node of each pick (index along its beam), first on ties."""
        return self.picks_many(points)

    def picks_many(self, points: FloatArray) -> IntArray:
        """(..., n_picks) :meth:`picks` at a pose or at poses (``points``: (..., n_points, 3))."""
        if self.pick_start.size == 0:
            return np.zeros((*points.shape[:-2], 0), dtype=np.int64)
        d = points.take(self.pick_nodes, -2) - points.take(self.pick_points, -2)
        d2 = np.einsum("...ij,...ij->...i", d, d)
        low = np.minimum.reduceat(d2, self.pick_start, axis=-1)
        # the first candidate at the lowest distance of each pick
        at = np.where(d2 == low.take(self.pick_of, -1), np.arange(d2.shape[-1]), d2.shape[-1])
        return (np.minimum.reduceat(at, self.pick_start, axis=-1)
                - self.pick_start).astype(np.int64)


_EMPTY = np.zeros(0, dtype=np.int64)
