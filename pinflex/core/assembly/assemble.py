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
  eliminated: ``z = T_c q`` (:mod:`pinflex.core.elimination`, :mod:`pinflex.core.condensation`).

``K = T^T K_raw T`` and ``M = T^T M_raw T`` with ``T = T_tree T_c``: sparse for large
models; for small ones (the usual robot at one pose) dense, block by block over the tree
coordinates, then eliminated (:mod:`pinflex.core.assembly.raw`).

What depends on the topology only (the z layout, which columns each block involves,
where each entry goes, the validation of the structure) is an
:class:`~pinflex.core.assembly.plan.AssemblyPlan`, made once and reused for every pose of
one robot: per pose only the numbers are computed (and the rank tests made).
"""

from __future__ import annotations

from collections.abc import MutableMapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.links import BeamMatrices, grouped_beam_matrices
from pinflex.core.assembly.plan import FORMULATIONS, AssemblyPlan, cached_plan, check_formulation
from pinflex.core.assembly.points import PoseArrays
from pinflex.core.assembly.raw import raw_matrices
from pinflex.core.assembly.tree import TreeBuilder
from pinflex.core.elimination import Elimination, eliminate
from pinflex.core.storage import DENSE_MAX
from pinflex.core.structure import Attachment, Structure
from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]

__all__ = ["FORMULATIONS", "Assembly", "assemble", "closure_rows"]


@dataclass(frozen=True)
class Assembly:
    """Assembled stiffness and mass of a structure.

    Attributes:
        structure: the structure assembled.
        formulation: ``"exact"`` or ``"condensed"``.
        layout: raw coordinate layout.
        K: (n, n) stiffness in generalised coordinates q: a dense ndarray for models of
            up to :data:`~pinflex.core.storage.DENSE_MAX` coordinates, scipy.sparse
            CSR above (use :func:`~pinflex.core.storage.dense` for an array either way).
        M: (n, n) mass (dense or sparse as ``K``).
        _T: (n_raw, n) map raw = T q when assembled sparse, else None (see ``T``).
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
    _T: sp.csr_matrix | None
    _K_raw: sp.csr_matrix | None
    beam_mats: dict[str, BeamMatrices]
    mechanisms: FloatArray
    mechanism_theta: FloatArray
    free_coords: tuple[tuple[int, int], ...]
    length: float
    closure_rank: int
    _M_raw: sp.csr_matrix | None
    builder: TreeBuilder = field(repr=False, compare=False)
    elimination: Elimination = field(repr=False, compare=False)

    @cached_property
    def T(self) -> FloatArray | sp.csr_matrix:
        """(n_raw, n) map raw = T q: sparse when assembled sparse, else dense, made on first use.

        A pose's analysis needs a few of its rows only (:meth:`raw_rows`); the 6-UPS's
        dense map is 298 KB, two fifths of what its assembly held when it was always made.
        """
        if self._T is not None:
            return self._T
        return self.builder.dense_map(self.elimination)

    def raw_rows(self, Q: FloatArray, rows: NDArray[Any]) -> FloatArray:
        """Raw displacements at ``rows`` of q-vectors ``Q`` ((n, k) or (n,)): ``T[rows] @ Q``.

        Rows as numpy indexes ``T`` with them. Without the dense map
        (:meth:`~pinflex.core.assembly.tree.TreeBuilder.raw_rows`) when assembled dense,
        whether or not :attr:`T` was made (the same numbers either way).
        """
        if self._T is not None:
            return np.asarray(self._T[rows] @ Q)
        if Q.ndim == 1:
            return self.builder.raw_rows(self.elimination, Q[:, None], rows)[:, 0]
        return self.builder.raw_rows(self.elimination, Q, rows)

    @property
    def K_raw(self) -> sp.csr_matrix:
        """(n_raw, n_raw) sparse stiffness in raw coordinates (built on demand)."""
        if self._K_raw is None:
            return raw_matrices(self.structure, self.layout, self.beam_mats)[0]
        return self._K_raw

    @property
    def M_raw(self) -> sp.csr_matrix:
        """(n_raw, n_raw) sparse mass in raw coordinates (built on demand)."""
        if self._M_raw is None:
            return raw_matrices(self.structure, self.layout, self.beam_mats)[1]
        return self._M_raw

    @property
    def q_scale(self) -> FloatArray:
        """(n,) size of each generalised coordinate: 1, or the robot's length for an angle.

        The units of the rank policy (:mod:`pinflex.core.rank`): [m] and [rad] x [m].
        """
        return self.builder.z_scale[self.elimination.masters]

    @property
    def n(self) -> int:
        """Number of generalised coordinates."""
        return int(self.K.shape[0])

    def attachment_rows(self, att: Attachment) -> FloatArray:
        """(6, n) map from q to the 6 displacements of a point of a body (world axes)."""
        return self.elimination.apply(self.builder.port(att))


def closure_rows(builder: TreeBuilder, s: Structure, n_z: int) -> list[FloatArray]:
    """The loop-closure equations ``C z = 0``: one (6 or 3, n_z) block per closure."""
    out = []
    for c in s.closures:
        d = builder.port(c.a) - builder.port(c.b)
        out.append(d if c.kind == "6d" else d[:3])
    return out


def assemble(s: Structure, formulation: str = "exact", plan: AssemblyPlan | None = None,
             *, plans: MutableMapping[Any, Any] | None = None) -> Assembly:
    """Assemble the generalised stiffness and mass matrices of a structure.

    Args:
        s: the structure at its pose.
        formulation: ``"exact"`` keeps every passive joint coordinate; ``"condensed"``
            eliminates those next to a flexible link by minimising its strain energy.
        plan: the :class:`~pinflex.core.assembly.plan.AssemblyPlan` of ``s``'s topology
            and this formulation, made once for many poses
            (:meth:`AssemblyPlan.of <pinflex.core.assembly.plan.AssemblyPlan.of>`); None:
            made here (or taken from ``plans``). The numbers are the same either way.
        plans: a value-keyed cache (a Robot's ``cache``) to keep the plans in, one per
            topology and formulation (:func:`~pinflex.core.assembly.plan.cached_plan`);
            instead of ``plan``.

    Returns:
        The :class:`Assembly`.

    Raises:
        ModelError: invalid structure or formulation, or a plan of another topology or
            formulation.
    """
    check_formulation(formulation)
    if plan is not None:
        if plans is not None:
            raise ModelError("assemble: give a plan or a cache of plans, not both")
        if plan.formulation != formulation:
            raise ModelError(f"robot {s.name!r}: an assembly plan of the "
                             f"{plan.formulation!r} formulation cannot assemble the "
                             f"{formulation!r} one")
        pose = plan.check(s)
    elif plans is not None:
        plan, pose = cached_plan(s, formulation, plans)
    else:
        plan = AssemblyPlan.of(s, formulation)  # validates s
        pose = plan.table.gather(s)
    layout = plan.layout
    length = plan.table.length(pose)
    mats, stacks = grouped_beam_matrices(s.beams, plan.projection.rotations)
    builder = TreeBuilder(s, layout, plan.tree, pose, length)
    closures = plan.closures.rows(builder, pose)
    C = closures
    if plan.condensation is not None:
        C = np.vstack([closures, *plan.condensation.rows(s, builder, mats)])
    elim = eliminate(C, builder.z_scale)
    T: sp.csr_matrix | None
    if elim.masters.size <= DENSE_MAX and all(st is not None for st in stacks):
        # Small models (a robot at one pose): K = P^T (sum of T_b^T K_b T_b) P; the dense
        # T = elim.apply(builder.dense_tree()) is made on demand (Assembly.T).
        # (A link of more than DENSE_MAX DOFs, kept sparse, is assembled sparse.)
        T = None
        K, M = plan.projection.generalised(s, builder, cast("list[FloatArray]", stacks),
                                           pose.stiffness, elim)
        K_raw = M_raw = None
    else:
        T = (builder.tree().T @ elim.T).tocsr()
        K_raw, M_raw = raw_matrices(s, layout, mats)
        Tt = T.T.tocsr()
        K = (Tt @ K_raw @ T).tocsr()
        M = (Tt @ M_raw @ T).tocsr()
        K = ((K + K.T) * 0.5).tocsr()
        M = ((M + M.T) * 0.5).tocsr()
    return finish(s, formulation, plan, pose, closures, builder, elim, mats, K, M, T, length,
                  K_raw, M_raw)


def finish(s: Structure, formulation: str, plan: AssemblyPlan, pose: PoseArrays,
           closures: FloatArray, builder: TreeBuilder, elim: Elimination,
           mats: dict[str, BeamMatrices], K: FloatArray | sp.csr_matrix,
           M: FloatArray | sp.csr_matrix, T: sp.csr_matrix | None, length: float,
           K_raw: sp.csr_matrix | None = None, M_raw: sp.csr_matrix | None = None,
           rigid: bool = False) -> Assembly:
    """The :class:`Assembly` of assembled numbers, with the pose's rank test (mechanisms).

    Shared by :func:`assemble` and :func:`pinflex.core.assembly.batch.assemble_many`
    (``rigid``: its rank test already found no mechanism).
    """
    if rigid:
        mech_q = np.zeros((elim.masters.size, 0))
        mech_theta = np.zeros((plan.mechanisms.free_z.size, 0))
    else:
        mech_q, mech_theta = plan.mechanisms.motions(closures, pose, builder.z_scale, elim)
    return Assembly(
        structure=s,
        formulation=formulation,
        layout=plan.layout,
        K=K,
        M=M,
        _T=T,
        _K_raw=K_raw,
        _M_raw=M_raw,
        beam_mats=mats,
        mechanisms=mech_q,
        mechanism_theta=mech_theta,
        free_coords=plan.mechanisms.free_coords,
        length=length,
        closure_rank=elim.rank,
        builder=builder,
        elimination=elim,
    )
