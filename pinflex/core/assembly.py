"""Assembly of the stiffness and mass matrices of a :class:`~pinflex.core.structure.Structure`.

Coordinates, from the most detailed to the final ones:

* raw ``x``: 6 displacements per beam node and per rigid body, plus the coordinates
  ``theta`` of every joint (layout in :class:`Layout`). Element matrices live here.
* tree ``z``: the independent ones of the joint tree: beam nodes (except the node a
  beam hangs on through its parent joint) and joint coordinates. Along the tree, a
  child's displacement at the joint is its parent's plus ``H theta`` (eq. 8), and rigid
  offsets carry it to the child's reference point (eq. 7): ``x = T_tree z``.
* generalised ``q``: what remains after the loop closures (and, in the ``condensed``
  formulation, the strain-energy minimisation over passive joint coordinates) are
  eliminated: ``z = T_c q`` (:mod:`pinflex.core.condensation`).

``K = T^T K_raw T`` and ``M = T^T M_raw T`` with ``T = T_tree T_c``, all sparse.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.condensation import Elimination, eliminate, null_space
from pinflex.core.elements import beam as beam_elements
from pinflex.core.joints import offset_rows, rigid_offset
from pinflex.core.sections import Material, Section
from pinflex.core.structure import GROUND, Attachment, Beam, Joint, Structure
from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

FORMULATIONS = ("exact", "condensed")


@dataclass(frozen=True)
class Layout:
    """Where each body's and joint's raw coordinates are.

    Attributes:
        beam_offset: raw index of node 0 of each beam (node i at offset + 6 i).
        beam_nodes: number of nodes of each beam.
        rigid_offset: raw index of the 6 displacements of each rigid body.
        joint_offset: raw index of the first coordinate of each joint.
        n_raw: number of raw coordinates.
    """

    beam_offset: dict[str, int]
    beam_nodes: dict[str, int]
    rigid_offset: dict[str, int]
    joint_offset: dict[str, int]
    n_raw: int

    @staticmethod
    def of(s: Structure) -> Layout:
        """Lay out the raw coordinates of ``s``: beams, rigid bodies, joints."""
        off = 0
        bo, bn, ro, jo = {}, {}, {}, {}
        for b in s.beams:
            bo[b.name] = off
            bn[b.name] = b.nodes.shape[0]
            off += b.size
        for r in s.rigid:
            ro[r.name] = off
            off += 6
        for j in s.joints:
            jo[j.name] = off
            off += j.dof
        return Layout(bo, bn, ro, jo, off)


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


class _TreeBuilder:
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
        if self.layout.n_raw * self.n_z <= 4_000_000:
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
        for (name, i), z0 in self.node_z.items():
            o = lay.beam_offset[name] + 6 * i
            T[o : o + 6, z0 : z0 + 6] = np.eye(6)
        for name, z0 in self.internal_z.items():
            b = self.beams[name]
            o = lay.beam_offset[name] + 6 * b.nodes.shape[0]
            T[o : o + b.n_internal, z0 : z0 + b.n_internal] = np.eye(b.n_internal)
        for j in self.s.joints:
            jc, z0 = self.theta_z[j.name]
            T[lay.joint_offset[j.name] + np.array(jc, dtype=np.int64),
              z0 + np.arange(len(jc))] = 1.0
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


def characteristic_length(s: Structure) -> float:
    """Size of the robot [m]: the diagonal of the box around its nodes and joints."""
    pts = [b.nodes for b in s.beams] + [j.child.point[None, :] for j in s.joints]
    allp = np.vstack(pts) if pts else np.zeros((1, 3))
    return max(float(np.linalg.norm(allp.max(0) - allp.min(0))), 1e-3)


@dataclass(frozen=True)
class BeamMatrices:
    """World-axes stiffness and mass of one flexible link over its raw coordinates.

    Attributes:
        K: (6 m + e, 6 m + e) stiffness [N/m, N, N m], nodes then internal coordinates.
        M: (6 m + e, 6 m + e) mass.
    """

    K: FloatArray
    M: FloatArray


@lru_cache(maxsize=1024)
def _local_link(
    lengths: tuple[float, ...], section: Section, material: Material, theory: str, lumped: bool,
    sections: tuple[Section, ...] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """A straight beam's assembled stiffness and mass in its local axes (cached).

    They depend only on the element lengths, the section, the material and the theory,
    not on the pose: per pose only the rotation is applied.
    """
    L = np.array(lengths)
    n = L.size
    secs = sections if sections is not None else (section,) * n  # per element
    ky, kz = np.array([s.shear_factors(material.nu) for s in secs]).T
    A, Iy, Iz, J = (np.array([getattr(s, a) for s in secs]) for a in ("A", "Iy", "Iz", "J"))
    E, G, rho = (np.full(n, v) for v in (material.E, material.G, material.rho))
    props = beam_elements.ElementProps(L, A, Iy, Iz, J, E, G, rho, ky, kz)
    K = beam_elements.assemble_chain(beam_elements.local_stiffness(props, theory))
    M = beam_elements.assemble_chain(beam_elements.local_mass(props, theory, lumped=lumped))
    K.flags.writeable = False
    M.flags.writeable = False
    return K, M


def local_link_matrices(b: Beam) -> tuple[FloatArray, FloatArray]:
    """Stiffness and mass of a link in its own axes (:func:`beam_axes`), over its raw DOFs."""
    if b.local_K is not None and b.local_M is not None:
        return b.local_K, b.local_M
    L = np.linalg.norm(np.diff(b.nodes, axis=0), axis=1)
    if np.any(L <= 1e-12):
        raise ModelError(f"link {b.name!r}: zero-length beam element")
    key = tuple(np.round(L, 12).tolist())
    return _local_link(key, b.section, b.material, b.theory, b.mass_model == "lumped",
                       b.sections)


def beam_axes(b: Beam) -> FloatArray:
    """(3, 3) rows = the axes of the link's local matrices, in world coordinates."""
    if b.axes is not None:
        return b.axes
    return beam_elements.axes_of(b.nodes[0], b.nodes[-1], b.z_ref, b.x_ref)


def rotate_block(A: FloatArray, R: FloatArray, n_nodes: int) -> FloatArray:
    """``T^T A T`` for ``T`` = blockdiag(R, ..., R (2 per node), I (internal coordinates)).

    Args:
        A: (6 m + e, 6 m + e) matrix in local axes.
        R: (3, 3) rows = local axes in world coordinates.
        n_nodes: m.
    """
    k = 2 * n_nodes
    d = 3 * k
    out = np.array(A, dtype=float, copy=True)
    blocks = A[:d, :d].reshape(k, 3, k, 3).transpose(0, 2, 1, 3)  # (k, k, 3, 3)
    out[:d, :d] = (R.T @ blocks @ R).transpose(0, 2, 1, 3).reshape(d, d)
    if A.shape[0] > d:
        out[:d, d:] = (R.T @ A[:d, d:].reshape(k, 3, -1)).reshape(d, -1)
        out[d:, :d] = out[:d, d:].T
    return out


def beam_matrices(b: Beam) -> BeamMatrices:
    """Stiffness and mass of a flexible link in world axes, over its raw coordinates.

    Raises:
        ModelError: zero-length element.
    """
    R = beam_axes(b)
    m = b.nodes.shape[0]
    Kl, Ml = local_link_matrices(b)
    return BeamMatrices(rotate_block(Kl, R, m), rotate_block(Ml, R, m))


@dataclass(frozen=True)
class Assembly:
    """Assembled stiffness and mass of a structure.

    Attributes:
        structure: the structure assembled.
        formulation: ``"exact"`` or ``"condensed"``.
        layout: raw coordinate layout.
        K: (n, n) stiffness in generalised coordinates q: a dense ndarray for models of
            up to :data:`DENSE_RAW` raw coordinates, scipy.sparse CSR above (use
            :func:`dense` to get an array either way).
        M: (n, n) mass (dense or sparse as ``K``).
        T: (n_raw, n) map raw = T q (dense for small models, sparse above, as ``K``).
        _K_raw: sparse raw stiffness when assembled sparse, else None (see ``K_raw``).
        _M_raw: sparse raw mass when assembled sparse, else None (see ``M_raw``).
        beam_mats: element matrices of each beam (for energies and recovery).
        mechanisms: (n, r) basis of the zero-stiffness motions in q (kinematic rank test).
        mechanism_theta: (n_theta_free, r) the same motions as free joint coordinates.
        free_coords: (n_theta_free,) (joint index, column) of each free joint coordinate.
        length: characteristic length of the robot [m].
        closure_rank: number of independent closure (+condensation) equations.
    """

    structure: Structure
    formulation: str
    layout: Layout
    K: FloatArray | sp.csr_matrix
    M: FloatArray | sp.csr_matrix
    T: FloatArray | sp.csr_matrix
    _K_raw: sp.csr_matrix | None
    beam_mats: dict[str, BeamMatrices]
    mechanisms: FloatArray
    mechanism_theta: FloatArray
    free_coords: tuple[tuple[int, int], ...]
    length: float
    closure_rank: int
    _M_raw: sp.csr_matrix | None
    builder: _TreeBuilder = field(repr=False, compare=False)
    elimination: Elimination = field(repr=False, compare=False)

    @property
    def K_raw(self) -> sp.csr_matrix:
        """(n_raw, n_raw) sparse stiffness in raw coordinates (built on demand)."""
        if self._K_raw is None:
            return _raw_matrices(self.structure, self.layout, self.beam_mats)[0]
        return self._K_raw

    @property
    def M_raw(self) -> sp.csr_matrix:
        """(n_raw, n_raw) sparse mass in raw coordinates (built on demand)."""
        if self._M_raw is None:
            return _raw_matrices(self.structure, self.layout, self.beam_mats)[1]
        return self._M_raw

    @property
    def n(self) -> int:
        """Number of generalised coordinates."""
        return int(self.K.shape[0])

    def attachment_rows(self, att: Attachment) -> FloatArray:
        """(6, n) map from q to the 6 displacements of a point of a body (world axes)."""
        return self.elimination.apply(self.builder.port(att))



DENSE_RAW = 3000  # models up to this many raw coordinates are assembled dense


def dense(A: FloatArray | sp.spmatrix) -> FloatArray:
    """A matrix of an :class:`Assembly` as a dense array (they are dense or sparse by size)."""
    return cast(sp.spmatrix, A).toarray() if sp.issparse(A) else np.asarray(A)


def _project_blocks(
    s: Structure, layout: Layout, mats: dict[str, BeamMatrices], T: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Dense ``T^T K_raw T`` and ``T^T M_raw T`` from the block-diagonal raw matrices."""
    n = T.shape[1]
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    for b in s.beams:
        o = layout.beam_offset[b.name]
        Tb = T[o : o + b.size]
        K += Tb.T @ mats[b.name].K @ Tb
        M += Tb.T @ mats[b.name].M @ Tb
    for r in s.rigid:
        if r.parts:
            o = layout.rigid_offset[r.name]
            Tb = T[o : o + 6]
            M += Tb.T @ sum(p.at(r.reference) for p in r.parts) @ Tb
    for j in s.joints:
        if j.dof and np.any(j.stiffness > 0):
            o = layout.joint_offset[j.name]
            Tb = T[o : o + j.dof]
            K += (Tb.T * j.stiffness) @ Tb
    return 0.5 * (K + K.T), 0.5 * (M + M.T)


def _raw_matrices(
    s: Structure, layout: Layout, mats: dict[str, BeamMatrices]
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    rk, ck, vk, vm = [], [], [], []
    for b in s.beams:
        bm = mats[b.name]
        idx = layout.beam_offset[b.name] + np.arange(b.size)
        rk.append(np.repeat(idx, b.size))
        ck.append(np.tile(idx, b.size))
        vk.append(bm.K.ravel())
        vm.append(bm.M.ravel())
    rm, cm, vmr = list(rk), list(ck), list(vm)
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

    def coo(r: list, c: list, v: list) -> sp.csr_matrix:
        if not r:
            return sp.csr_matrix((n, n))
        return sp.csr_matrix(
            (np.concatenate(v), (np.concatenate(r), np.concatenate(c))), shape=(n, n)
        )

    return coo(rk, ck, vk), coo(rm, cm, vmr)


def _closure_rows(builder: _TreeBuilder, s: Structure, n_z: int) -> list[FloatArray]:
    out = []
    for c in s.closures:
        d = builder.port(c.a) - builder.port(c.b)
        out.append(d if c.kind == "6d" else d[:3])
    return out


def condensation_targets(s: Structure) -> list[tuple[Joint, Beam, int]]:
    """Passive joints whose coordinates the ``condensed`` formulation eliminates.

    A free joint (no stiffness, not an actuator) next to a flexible link: its child if
    the child is a beam, else its parent if that is a beam. Joints between two rigid
    bodies keep their coordinates.

    Returns:
        (joint, adjacent beam, node index of that beam at the joint) triples.
    """
    beams = {b.name: b for b in s.beams}
    out = []
    for j in s.joints:
        if not j.free or j.actuated:
            continue
        for att in (j.child, j.parent):
            if att.body in beams:
                b = beams[att.body]
                out.append((j, b, b.nearest_node(att.point)))
                break
    return out


def _condensation_rows(
    builder: _TreeBuilder, s: Structure, mats: dict[str, BeamMatrices]
) -> list[FloatArray]:
    out = []
    for j, b, i in condensation_targets(s):
        f = mats[b.name].K[6 * i : 6 * i + 6] @ builder.link_rows(b.name)
        Hi = rigid_offset(b.nodes[i] - j.child.point) @ j.axes
        out.append(Hi.T @ f)
    return out


_VALID: dict[tuple[object, ...], bool] = {}


def _validate(s: Structure) -> None:
    """``s.validate()``, skipped for a topology already validated (a new pose of a robot)."""
    key = (
        s.name,
        tuple((b.name, b.nodes.shape[0], b.kind, id(b.local_K)) for b in s.beams),
        tuple(r.name for r in s.rigid),
        tuple((j.name, j.parent.body, j.child.body, j.dof, tuple(j.stiffness)) for j in s.joints),
        tuple((c.name, c.a.body, c.b.body, c.kind) for c in s.closures),
    )
    if key in _VALID:
        for b in s.beams:  # what a pose can change: element lengths
            seg = np.diff(b.nodes, axis=0)
            if np.any(np.einsum("ij,ij->i", seg, seg) <= 1e-24) and b.kind == "elements":
                s.validate()
        return
    s.validate()
    if len(_VALID) > 256:
        _VALID.clear()
    _VALID[key] = True


def assemble(s: Structure, formulation: str = "exact") -> Assembly:
    """Assemble the generalised stiffness and mass matrices of a structure.

    Args:
        s: the structure at its pose.
        formulation: ``"exact"`` keeps every passive joint coordinate; ``"condensed"``
            eliminates those next to a flexible link by minimising its strain energy.

    Returns:
        The :class:`Assembly`.

    Raises:
        ModelError: invalid structure or formulation.
    """
    if formulation not in FORMULATIONS:
        raise ModelError(
            f"formulation {formulation!r} is unknown; valid: {', '.join(FORMULATIONS)}"
        )
    _validate(s)
    layout = Layout.of(s)
    length = characteristic_length(s)
    mats = {b.name: beam_matrices(b) for b in s.beams}
    builder = _TreeBuilder(s, layout, length=length)
    n_z = builder.n_z
    eqs = _closure_rows(builder, s, n_z)
    closure_rows = list(eqs)
    if formulation == "condensed":
        eqs += _condensation_rows(builder, s, mats)
    C = np.vstack(eqs) if eqs else np.zeros((0, n_z))
    elim = eliminate(C, builder.z_scale)
    T: FloatArray | sp.csr_matrix
    if layout.n_raw <= DENSE_RAW and layout.n_raw * n_z <= 4_000_000:
        # Small models (a robot at one pose): dense T, K = sum of T_b^T K_b T_b.
        T = elim.apply(builder.dense_tree())
        K, M = _project_blocks(s, layout, mats, T)
        K_raw = M_raw = None
    else:
        T = (builder.tree().T @ elim.T).tocsr()
        K_raw, M_raw = _raw_matrices(s, layout, mats)
        Tt = T.T.tocsr()
        K = (Tt @ K_raw @ T).tocsr()
        M = (Tt @ M_raw @ T).tocsr()
        K = ((K + K.T) * 0.5).tocsr()
        M = ((M + M.T) * 0.5).tocsr()
    mech_q, mech_theta, free_coords = _mechanisms(s, builder, closure_rows, elim)
    return Assembly(
        structure=s,
        formulation=formulation,
        layout=layout,
        K=K,
        M=M,
        T=T,
        _K_raw=K_raw,
        _M_raw=M_raw,
        beam_mats=mats,
        mechanisms=mech_q,
        mechanism_theta=mech_theta,
        free_coords=free_coords,
        length=length,
        closure_rank=elim.rank,
        builder=builder,
        elimination=elim,
    )


def _mechanisms(
    s: Structure, builder: _TreeBuilder, closure_rows: list[FloatArray], elim: Elimination
) -> tuple[FloatArray, FloatArray, tuple[tuple[int, int], ...]]:
    """Zero-stiffness motions by a rank test on the rigid-link kinematics.

    A motion without strain keeps every beam rigid and every sprung joint still, so the
    strain-free motions are the null space of the closure equations written in the free
    joint coordinates of the rigid-link mechanism. Its dimension does not depend on the
    mesh and needs no threshold on frequencies.

    The rigid-link map ``z = S t`` (t: free joint coordinates) is built from the tree map
    already at hand: beams in tree order, each beam's nodes follow its entry node rigidly,
    whose rows only involve its ancestors'; the closure equations become ``C S``.
    """
    n_z = builder.n_z
    free = [k for k in range(n_z) if builder.z_joint[k] >= 0
            and s.joints[builder.z_joint[k]].stiffness[
                builder.z_raw[k] - builder.layout.joint_offset[s.joints[builder.z_joint[k]].name]
            ] == 0.0]
    n_t = len(free)
    S = np.zeros((n_z, n_t))
    S[free, np.arange(n_t)] = 1.0
    for j in s.tree_order():
        name = j.child.body
        if name not in builder.beams:
            continue
        b = builder.beams[name]
        e = builder.entry_node[name]
        ke = builder.entry_rows[name] @ S
        for i in range(b.nodes.shape[0]):
            if i != e:
                z0 = builder.node_z[(name, i)]
                S[z0 : z0 + 6] = offset_rows(b.nodes[i] - b.nodes[e], ke)
    lay = builder.layout
    free_coords = tuple(
        (int(builder.z_joint[k]),
         int(builder.z_raw[k] - lay.joint_offset[s.joints[builder.z_joint[k]].name]))
        for k in free
    )
    C = np.vstack(closure_rows) @ S if closure_rows else np.zeros((0, n_t))
    N = null_space(C, builder.z_scale[free])
    if N.size == 0:
        return np.zeros((elim.masters.size, 0)), np.zeros((n_t, 0)), free_coords
    z = S @ N
    return z[elim.masters], N, free_coords
