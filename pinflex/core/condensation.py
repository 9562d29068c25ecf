"""Elimination of constraints and of passive joint coordinates, without Lagrange multipliers.

Two things reduce the tree coordinates ``z`` of :mod:`pinflex.core.assembly` to the final
generalised coordinates ``q``:

* loop closures: linear equations ``C z = 0`` (two attachments move together);
* in the ``condensed`` formulation, the seed paper's eqs. 10-16: every passive joint
  coordinate adjacent to a flexible link takes the value that minimises that link's
  strain energy, ``dV/dtheta = H_i^T f_i = 0``, where ``f_i`` is the link's elastic
  force at its node ``i`` on the joint and ``H_i`` the joint's motion seen at that node.
  Substituting ``theta = Y u`` (eqs. 11-12) in both the stiffness and the mass (eqs. 14
  and 19) is the same as imposing these equations on the exact model.

Both kinds are eliminated together by a master-slave partition chosen by a
rank-revealing (column-pivoted) QR factorisation, ``z = T_c q``: redundant closure
equations (a rigid planar loop closed in 3-D) are detected and dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

RANK_TOL = 1e-10


@dataclass(frozen=True)
class Elimination:
    """Result of eliminating linear constraints ``C z = 0``.

    Attributes:
        n_z: number of coordinates before elimination.
        masters: (n_q,) indices of the z coordinates kept as q.
        rank: number of independent constraint equations.
        n_equations: number of equations given.
        slaves: (rank,) indices of the z coordinates eliminated.
        X: (rank, n_q) dense ``z[slaves] = X q``.
    """

    n_z: int
    masters: NDArray[np.int64]
    rank: int
    n_equations: int
    slaves: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    X: FloatArray = field(default_factory=lambda: np.zeros((0, 0)))

    @cached_property
    def T(self) -> sp.csr_matrix:
        """(n_z, n_q) sparse map ``z = T q`` (built on first use)."""
        n_q = self.masters.size
        rows = [self.masters, np.repeat(self.slaves, n_q)]
        cols = [np.arange(n_q), np.tile(np.arange(n_q), self.slaves.size)]
        vals = [np.ones(n_q), self.X.ravel()]
        T = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(self.n_z, n_q),
        )
        T.eliminate_zeros()
        return T

    def apply(self, A: FloatArray) -> FloatArray:
        """``A @ T`` for a dense (k, n_z) ``A``, without forming ``T``."""
        out = A[:, self.masters]
        if self.slaves.size:
            out = out + A[:, self.slaves] @ self.X
        return out


def eliminate(C: FloatArray, col_scale: FloatArray, tol: float = RANK_TOL) -> Elimination:
    """Eliminate the constraints ``C z = 0`` by a pivoted-QR master-slave partition.

    Args:
        C: (m, n_z) constraint equations.
        col_scale: (n_z,) characteristic size of each coordinate (1 for translations [m],
            a robot length for rotations [rad]) so that pivoting compares like with like.
        tol: relative rank tolerance on the diagonal of R.

    Returns:
        The :class:`Elimination`; with no (independent) equation ``T`` is the identity.
    """
    n_z = C.shape[1]
    m = C.shape[0]
    if m == 0:
        return Elimination(n_z, np.arange(n_z), 0, 0)
    Cs = _normalised_rows(C, col_scale)
    if Cs.shape[0] == 0:
        return Elimination(n_z, np.arange(n_z), 0, m)
    _, R, perm = sla.qr(Cs, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > tol * d[0])) if d.size and d[0] > 0 else 0
    slaves = perm[:rank]
    masters_perm = perm[rank:]
    X = sla.solve_triangular(R[:rank, :rank], -R[:rank, rank:])  # scaled coordinates
    X = (col_scale[slaves][:, None] * X) / col_scale[masters_perm][None, :]
    X[np.abs(X) < 1e-14 * max(1.0, float(np.abs(X).max(initial=0.0)))] = 0.0
    order = np.argsort(masters_perm)
    masters = masters_perm[order]
    X = X[:, order]
    return Elimination(n_z, masters, rank, m, slaves.astype(np.int64), X)


def null_space(C: FloatArray, col_scale: FloatArray, tol: float = 1e-9) -> FloatArray:
    """Orthonormal (in scaled coordinates) null space of ``C``, by SVD (a rank test).

    Args:
        C: (m, n) equations.
        col_scale: (n,) characteristic size of each coordinate.
        tol: relative tolerance on the singular values.

    Returns:
        (n, r) basis of ``{x : C x = 0}`` in unscaled coordinates.
    """
    n = C.shape[1]
    if n == 0:
        return np.zeros((0, 0))
    if C.shape[0] == 0:
        return np.eye(n)
    Cs = _normalised_rows(C, col_scale)
    if Cs.shape[0] == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(Cs, full_matrices=True)
    rank = int(np.sum(s > tol * s[0])) if s.size and s[0] > 0 else 0
    N = vt[rank:].T * col_scale[:, None]
    return N


def _normalised_rows(C: FloatArray, col_scale: FloatArray) -> FloatArray:
    """Scale columns, clear round-off entries, drop empty rows, normalise the others."""
    Cs = C * col_scale[None, :]
    big = float(np.abs(Cs).max(initial=0.0))
    Cs = np.where(np.abs(Cs) > 1e-13 * big, Cs, 0.0)
    norms = np.linalg.norm(Cs, axis=1)
    keep = norms > 1e-10 * big
    return Cs[keep] / norms[keep, None]
