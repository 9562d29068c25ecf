"""Raw assembly: block matrices of links, rigid bodies (eq. 17) and sprung joints.

Either projected block by block onto the tree coordinates ``z`` and then onto the
generalised ones ``q`` (small models, dense), or assembled as sparse COO matrices over the
raw coordinates (large models).

The dense projection: each block's rows of the tree map involve few z coordinates (its
support, fixed by the topology: a :class:`Projection` of the plan), so its
``T_b^T K_b T_b`` is a small matrix, computed for all equal blocks at once and summed
into ``K_z`` at precomputed places. The loop-closure elimination ``z = P q``
(``P[masters] = I``, ``P[slaves] = X``) then gives ``K = P^T K_z P``; ``X`` involves only
the few coordinates the closures touch.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.links import BeamMatrices
from pinflex.core.assembly.program import TreeProgram, frozen
from pinflex.core.assembly.tree import TreeBuilder
from pinflex.core.elimination import Elimination
from pinflex.core.structure import Beam, Structure

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

PLACES_KEPT = 8
"""Partitions (master-slave splits) of one projection whose places are kept."""


@dataclass(frozen=True)
class BeamGroup:
    """Links whose blocks have the same shape: projected together.

    Attributes:
        index: the links (indices in ``structure.beams``).
        stack: their rotation group (:attr:`Projection.rotations`) and their places in it
            (None: all of it, in order).
        entry: (6,) their rows (within a link) of the entry node.
        other: their other rows (each one a z coordinate of its own).
        cols: (B, k_e) columns of the tree's ``V`` of each link's entry block.
        z: (B, k) each link's support: the z coordinates of its block's rows and columns,
            ``k = k_e + other.size``.
    """

    index: tuple[int, ...]
    stack: tuple[int, IntArray | None]
    entry: IntArray
    other: IntArray
    cols: IntArray
    z: IntArray


@dataclass(frozen=True)
class RigidGroup:
    """The rigid bodies with mass, projected together.

    Attributes:
        index: their indices in ``structure.rigid``.
        cols: (B, k) columns of ``V`` of each body's block (padded with the zero column).
        z: (B, k) their z coordinates (``n_z`` for the pad).
    """

    index: tuple[int, ...]
    cols: IntArray
    z: IntArray


@dataclass(frozen=True)
class Projection:
    """The dense projection of the raw blocks onto the tree coordinates (see module).

    Attributes:
        n_z: number of tree coordinates.
        rotations: the links rotated together (equal node counts and sizes).
        beams: the links, grouped (equal rotation group, size and entry node).
        rigid: the rigid bodies with mass, grouped.
        spring_z: z coordinates of the sprung joint coordinates.
        spring_at: their positions in the stacked joint stiffnesses.
        _places: per partition of the elimination (its slaves), where each projected
            value goes (:meth:`_placement`); a few kept, made on first use.
    """

    n_z: int
    rotations: tuple[tuple[int, ...], ...]
    beams: tuple[BeamGroup, ...]
    rigid: tuple[RigidGroup, ...]
    spring_z: IntArray
    spring_at: IntArray
    _places: dict[bytes, tuple[IntArray, int]] = field(default_factory=dict, repr=False,
                                                       compare=False)

    @staticmethod
    def of(s: Structure, prog: TreeProgram, sprung: NDArray[np.bool_]) -> Projection:
        """The projection of ``s`` (``sprung``: (n_theta,) coordinates with stiffness)."""
        n_z = prog.n_z
        rot: dict[tuple[int, int], list[int]] = {}
        groups: dict[tuple[int, int, int], list[int]] = {}
        for bi, b in enumerate(s.beams):
            rot.setdefault((b.nodes.shape[0], b.size), []).append(bi)
            groups.setdefault((b.nodes.shape[0], b.size, prog.entry_node[b.name]), []).append(bi)
        rotations = list(rot.values())
        beams = []
        for (m, size, e), idx in groups.items():
            ri = list(rot).index((m, size))
            stack = (ri, None if idx == rotations[ri] else
                     frozen(np.array([rotations[ri].index(i) for i in idx])))
            entry = np.arange(6 * e, 6 * e + 6)
            other = np.setdiff1d(np.arange(size), entry)
            blocks = [prog.block_cols(s.beams[i].name) for i in idx]
            ke = max(c.size for c in blocks)  # padded with the zero column (its z: n_z)
            cols = np.stack([np.concatenate([c, np.full(ke - c.size, prog.zero)]) for c in blocks])
            z_other = np.stack([_other_z(prog, s.beams[i], e) for i in idx])
            z = np.concatenate([prog.v_z[cols], z_other], axis=1)
            beams.append(BeamGroup(tuple(idx), stack, frozen(entry), frozen(other),
                                   frozen(cols), frozen(z)))
        massive = [ri for ri, r in enumerate(s.rigid) if r.parts]
        rigid = []
        if massive:
            blocks = [prog.block_cols(s.rigid[i].name) for i in massive]
            k = max(c.size for c in blocks)
            cols = np.stack([np.concatenate([c, np.full(k - c.size, prog.zero)]) for c in blocks])
            rigid.append(RigidGroup(tuple(massive), frozen(cols), frozen(prog.v_z[cols])))
        at = np.flatnonzero(sprung)
        return Projection(n_z, tuple(tuple(g) for g in rotations), tuple(beams), tuple(rigid),
                          frozen(prog.theta_z[at]), frozen(at))

    def generalised(self, s: Structure, tree: TreeBuilder, stacks: list[FloatArray],
                    stiffness: FloatArray, elim: Elimination) -> tuple[FloatArray, FloatArray]:
        """(n_q, n_q) ``K = P^T T_tree^T K_raw T_tree P`` and ``M`` the same, symmetric.

        Each block's (symmetrised) projection on its support is summed straight into one
        buffer: ``K`` and ``M`` (master rows and columns, q order), then ``K_z`` and
        ``M_z`` at the slave rows (every column); ``X`` then corrects the columns the
        closures involve (see :func:`_correct`). ``K`` and ``M`` are views of it.

        Args:
            s: the structure.
            tree: its tree map at the pose.
            stacks: per rotation group, its (2, B, n, n) world stiffnesses and masses.
            stiffness: (n_theta,) the joint stiffnesses (stacked).
            elim: the elimination of the closure (and condensation) equations.
        """
        return self.generalised_of([s], tree.V, stacks, stiffness, elim, elim.X)

    def generalised_of(self, ss: list[Structure], V: FloatArray, stacks: list[FloatArray],
                       stiffness: FloatArray, elim: Elimination, X: FloatArray
                       ) -> tuple[FloatArray, FloatArray]:
        """(..., n_q, n_q) :meth:`generalised` at a pose, or at poses of one partition.

        The same numbers; a leading axis of ``P`` poses on every array but ``ss`` (none
        for one pose, as :meth:`generalised` calls it).

        Args:
            ss: the structures, one per pose.
            V: (..., 6, n_v) their tree blocks.
            stacks: per rotation group, (..., 2, B, n, n) world stiffnesses and masses.
            stiffness: (..., n_theta) the joint stiffnesses.
            elim: an elimination of the partition (its masters and slaves).
            X: (..., r, n_q) each pose's ``z[slaves] = X q``.
        """
        key = elim.slaves.tobytes()
        kept = self._places.get(key)
        if kept is None:
            if len(self._places) >= PLACES_KEPT:
                self._places.clear()
            kept = self._places[key] = self._placement(elim)
        at, dump = kept
        lead = V.shape[:-2]
        val: list[FloatArray] = [stiffness.take(self.spring_at, -1)]
        for g in self.beams:
            KM = stacks[g.stack[0]]
            if g.stack[1] is not None:
                KM = KM.take(g.stack[1], -3)
            nb, ke = g.cols.shape
            # (..., 1, nb, 6, ke): each link's entry block, alike for K and M
            A = V.take(g.cols.ravel(), -1).reshape(*lead, 1, 6, nb, ke).swapaxes(-3, -2)
            KT = np.concatenate([KM.take(g.entry, -1) @ A, KM.take(g.other, -1)], axis=-1)
            top = A.swapaxes(-1, -2) @ KT.take(g.entry, -2)
            blk = np.concatenate([top, KT.take(g.other, -2)], axis=-2)
            blk = 0.5 * (blk + blk.swapaxes(-1, -2))
            val += [blk[..., 0, :, :, :].reshape(*lead, -1),
                    blk[..., 1, :, :, :].reshape(*lead, -1)]
        for rg in self.rigid:
            nb, k = rg.cols.shape
            A = V.take(rg.cols.ravel(), -1).reshape(*lead, 6, nb, k).swapaxes(-3, -2)
            Mb = _rigid_masses(ss, rg.index)
            blk = A.swapaxes(-1, -2) @ (Mb if lead else Mb[0]) @ A
            val.append((0.5 * (blk + blk.swapaxes(-1, -2))).reshape(*lead, -1))
        n_q, r = elim.masters.size, elim.slaves.size
        size = dump + 1
        n = len(ss)
        places = at if not lead else (at[None, :] + size * np.arange(n)[:, None]).ravel()
        buf: FloatArray = np.bincount(places, np.concatenate(val, axis=-1).ravel(),
                                      minlength=n * size).astype(float, copy=False)
        buf = buf.reshape(*lead, size)
        KM = buf[..., : 2 * n_q * n_q].reshape(*lead, 2, n_q, n_q)
        _correct(KM, buf[..., 2 * n_q * n_q : dump].reshape(*lead, 2, r, self.n_z), X)
        return KM[..., 0, :, :], KM[..., 1, :, :]

    def _placement(self, elim: Elimination) -> tuple[IntArray, int]:
        """Where each value of :meth:`generalised` goes in its buffer, for this partition.

        The places depend on which z coordinates are masters and which slaves only (not
        on the pose's numbers), so they are kept per partition (:attr:`_places`): a robot
        away from singular poses keeps one.

        Returns:
            The place of every value, and the buffer's dump index (past ``K``, ``M`` and
            their slave rows).
        """
        m, sl = elim.masters, elim.slaves
        n_q, r, n_z = m.size, sl.size, self.n_z
        pz = np.empty(n_z, dtype=np.int64)  # z -> position: masters first (q), then slaves
        pz[m] = np.arange(n_q)
        pz[sl] = n_q + np.arange(r)
        master = pz < n_q
        s0 = n_q * n_q
        rows = np.where(master, pz * n_q, 2 * s0 + (pz - n_q) * n_z)  # K's rows
        to_m = np.where(master, s0, r * n_z)  # from K's rows to M's
        # The pad index n_z (zero rows and columns of padded blocks) goes anywhere: + 0.0.
        pz, master = np.append(pz, 0), np.append(master, True)
        rows, to_m = np.append(rows, 0), np.append(to_m, 0)
        dump = 2 * s0 + 2 * r * n_z  # (master row, slave column): their transposes are kept

        def place(z: IntArray) -> tuple[IntArray, IntArray]:
            f = rows[z][:, :, None] + pz[z][:, None, :]
            g = f + to_m[z][:, :, None]
            if r:
                bad = master[z][:, :, None] & ~master[z][:, None, :]
                f[bad] = g[bad] = dump
            return f.ravel(), g.ravel()

        idx: list[IntArray] = [rows[self.spring_z] + pz[self.spring_z]]
        for g in self.beams:
            idx += place(g.z)
        for rg in self.rigid:
            idx.append(place(rg.z)[1])
        return frozen(np.concatenate(idx)), dump


def _correct(KM: FloatArray, AS: FloatArray, X: FloatArray) -> None:
    """``K <- P^T A P`` in place, for ``K`` and ``M`` at once (at a pose, or at each pose).

    From ``K = A[m, m]`` and ``AS = A[s]`` (columns: masters, then slaves), ``A``
    symmetric. With ``D = A[m, s] X[:, c]`` (``c``: the columns where ``X`` is not zero, at
    any pose: a pose's zero columns add zeros) and ``G = X_c^T A[s, s] X_c``: rows ``c``
    take ``D^T``, and ``D[c] + G`` more on the columns ``c``; the columns ``c`` are then the
    rows' transpose (exactly symmetric).

    Args:
        KM: (..., 2, n_q, n_q) ``K`` and ``M``.
        AS: (..., 2, r, n_z) their slave rows.
        X: (..., r, n_q) ``z[slaves] = X q``.
    """
    n_q = KM.shape[-1]
    c = (np.flatnonzero(X.any(axis=tuple(range(X.ndim - 1)))) if X.size
         else np.zeros(0, dtype=np.int64))
    if not c.size:
        return
    Xc = X.take(c, -1)[..., None, :, :]  # (..., 1, r, |c|)
    Dt = Xc.swapaxes(-1, -2) @ AS[..., :n_q]  # (..., 2, |c|, n_q)
    rows = KM.take(c, -2) + Dt
    cc = Dt.take(c, -1).swapaxes(-1, -2) + Xc.swapaxes(-1, -2) @ (AS[..., n_q:] @ Xc)
    cc = rows.take(c, -1) + cc
    rows[..., c] = 0.5 * (cc + cc.swapaxes(-1, -2))
    KM[..., c, :] = rows
    KM[..., c] = rows.swapaxes(-1, -2)


def _other_z(prog: TreeProgram, b: Beam, e: int) -> IntArray:
    """Tree coordinates of a link's raw rows other than its entry node's, in row order."""
    m = b.nodes.shape[0]
    z = [prog.node_z[(b.name, i)] + k for i in range(m) if i != e for k in range(6)]
    if b.n_internal:
        z += range(prog.internal_z[b.name], prog.internal_z[b.name] + b.n_internal)
    return np.array(z, dtype=np.int64)


def _rigid_masses(ss: list[Structure], index: tuple[int, ...]) -> FloatArray:
    """(P, B, 6, 6) each body's mass at its reference, at each pose: its parts' sum.

    The same numbers as :meth:`pinflex.core.inertia.Inertia.at` of each part, summed, all
    parts of all poses at once (``ss``: the structures, one per pose, of one topology).
    """
    parts = [(n, p) for n, i in enumerate(index) for p in ss[0].rigid[i].parts]
    ref = np.array([s.rigid[index[n]].reference for s in ss for n, _ in parts], dtype=float)
    com = np.array([p.com for s in ss for i in index for p in s.rigid[i].parts], dtype=float)
    d = com - ref
    G = np.zeros((len(d), 6, 6))  # rigid_offset(d): I, and -skew(d) at the top right
    G[:, np.arange(6), np.arange(6)] = 1.0
    G[:, 0, 3] = G[:, 1, 4] = G[:, 2, 5] = -0.0
    G[:, 0, 4], G[:, 0, 5], G[:, 1, 5] = d[:, 2], -d[:, 1], d[:, 0]
    G[:, 1, 3], G[:, 2, 3], G[:, 2, 4] = -d[:, 2], d[:, 1], -d[:, 0]
    D = np.zeros((len(d), 6, 6))  # Inertia.dyad
    D[:, :3, :3] = np.array([p.mass for s in ss for i in index for p in s.rigid[i].parts],
                            dtype=float)[:, None, None] * np.eye(3)
    D[:, 3:, 3:] = np.array([p.inertia for s in ss for i in index for p in s.rigid[i].parts],
                            dtype=float)
    Mp = (G.transpose(0, 2, 1) @ D @ G).reshape(len(ss), len(parts), 6, 6)
    if len(parts) == len(index):
        return Mp
    out = np.zeros((len(ss), len(index), 6, 6))
    first = [True] * len(index)
    for k, (n, _) in enumerate(parts):
        out[:, n] = Mp[:, k] if first[n] else out[:, n] + Mp[:, k]
        first[n] = False
    return out


def raw_matrices(
    s: Structure, layout: Layout, mats: dict[str, BeamMatrices]
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Sparse ``K_raw`` and ``M_raw`` over the raw coordinates (COO assembly)."""
    Triplets = tuple[list[IntArray], list[IntArray], list[FloatArray]]  # rows, cols, values
    kt: Triplets = ([], [], [])
    mt: Triplets = ([], [], [])
    (rk, ck, vk), (rm, cm, vmr) = kt, mt
    for b in s.beams:
        bm = mats[b.name]
        idx = layout.beam_offset[b.name] + np.arange(b.size)
        for A, (rows, cols, vals) in ((bm.K, kt), (bm.M, mt)):
            if sp.issparse(A):  # a finely meshed link: its nonzeros only
                C = sp.coo_matrix(A)
                rows.append(idx[C.row])
                cols.append(idx[C.col])
                vals.append(C.data)
            else:
                rows.append(np.repeat(idx, b.size))
                cols.append(np.tile(idx, b.size))
                vals.append(np.asarray(A).ravel())
    for r in s.rigid:
        if not r.parts:
            continue
        Mb = sum(p.at(r.reference) for p in r.parts)
        idx = layout.rigid_offset[r.name] + np.arange(6)
        rm.append(np.repeat(idx, 6))
        cm.append(np.tile(idx, 6))
        vmr.append(np.asarray(Mb).ravel())
    for j in s.joints:
        if j.dof and np.any(j.stiffness > 0):
            idx = layout.joint_offset[j.name] + np.arange(j.dof)
            rk.append(idx)
            ck.append(idx)
            vk.append(j.stiffness.astype(float))
    n = layout.n_raw

    def coo(r: list[IntArray], c: list[IntArray], v: list[FloatArray]) -> sp.csr_matrix:
        if not r:
            return sp.csr_matrix((n, n))
        return sp.csr_matrix(
            (np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(n, n)
        )

    return coo(rk, ck, vk), coo(rm, cm, vmr)
