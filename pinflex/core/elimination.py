"""Elimination of the loop-closure equations, without Lagrange multipliers.

Loop closures are linear equations ``C z = 0`` on the tree coordinates ``z`` of
:mod:`pinflex.core.assembly` (two attachments move together). With the ``condensed``
formulation the rows of :mod:`pinflex.core.condensation` join them. They are eliminated
by a master-slave partition chosen by a rank-revealing (column-pivoted) QR
factorisation, ``z = T_c q``: redundant closure equations (a rigid planar loop closed in
3-D) are detected and dropped, with the rank policy of :mod:`pinflex.core.rank`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg.lapack import dgeqp3, dtrtrs

from pinflex.core.groups import equal_rows
from pinflex.core.rank import rank as numerical_rank
from pinflex.core.rank import ranks as numerical_ranks
from pinflex.core.rank import scaled_parts, scaled_rows

FloatArray = NDArray[np.float64]

PIVOT_PREFERENCE = 1e-2
"""Columns whose scaled norms are within this (relative) are pivoted in z order.

A symmetric robot's closure equations have columns of equal norm, and which of them the
pivoted QR takes then hangs on round-off: the 6-UPS's split changed with the pose (20
distinct splits over 31 poses), with the same frequencies to 1e-14. Weighting column ``j``
of ``n`` by ``1 + PIVOT_PREFERENCE (n - j) / n`` breaks such ties in a fixed order (2
splits over the same poses): where norms are equal the split no longer depends on the last
digits of the BLAS in use, and neighbouring poses share it (and their assembly places,
:meth:`~pinflex.core.assembly.raw.Projection._placement`). The weights are within 1 % of
one, so the rank test and the conditioning of the slave block are those of plain pivoting
to 1 %; they are a change of scale of the coordinates, undone in ``X``: the same
elimination. The slaves are then kept in z order (``X``'s rows with them), so one split is
one :class:`Elimination` layout whatever the pivot order.
"""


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
        """``A @ T`` for a dense (k, n_z) ``A``, without forming ``T``.

        Only the rows of ``A`` that involve a slave coordinate take the product with
        ``X`` (a tree map's rows mostly do not).
        """
        out = A[:, self.masters]
        if self.slaves.size:
            S = A[:, self.slaves]
            rows = np.flatnonzero(S.any(axis=1))
            if rows.size == A.shape[0]:
                out += S @ self.X
            elif rows.size:
                out[rows] += S[rows] @ self.X
        return out


def eliminate(C: FloatArray, col_scale: FloatArray) -> Elimination:
    """Eliminate the constraints ``C z = 0`` by a pivoted-QR master-slave partition.

    Args:
        C: (m, n_z) constraint equations.
        col_scale: (n_z,) characteristic size of each coordinate (1 for translations [m],
            a robot length for rotations [rad]) so that pivoting compares like with like.

    Returns:
        The :class:`Elimination`; with no (independent) equation ``T`` is the identity.

    Raises:
        ModelError: equations that are not finite (:func:`~pinflex.core.rank.scaled_rows`).
    """
    n_z = C.shape[1]
    m = C.shape[0]
    if m == 0:
        return Elimination(n_z, np.arange(n_z), 0, 0)
    col_scale = col_scale * _preference(n_z)
    # Only the coordinates the equations involve can be slaves, and the others' columns of
    # X are zero: the QR is made on those columns (24 of the 6-UPS's 168 z).
    cols = np.flatnonzero(np.any(C != 0.0, axis=0))
    Cs = scaled_rows(C[:, cols], col_scale[cols], what="closure elimination")
    if Cs.shape[0] == 0:
        return Elimination(n_z, np.arange(n_z), 0, m)
    R, perm = _pivoted_qr(Cs)
    rank = numerical_rank(np.abs(np.diag(R)), what="closure elimination")
    return _solved([(R, perm)], col_scale[None], cols, rank, n_z, m)[0]


def eliminate_many(C: FloatArray, col_scale: FloatArray) -> list[Elimination]:
    """:func:`eliminate` at each of ``P`` poses: the same eliminations, bit for bit.

    The arithmetic of poses alike is done for them together: poses whose equations involve
    the same coordinates and keep the same rows are scaled together, and those whose
    pivoted QR chose the same split are solved and laid out together; each pose's QR
    (``geqp3``) and triangular solve (``trtrs``) stay its own LAPACK calls. A pose unlike
    the others of its group takes :func:`eliminate`.

    Args:
        C: (P, m, n_z) each pose's constraint equations.
        col_scale: (P, n_z) each pose's coordinate sizes.

    Returns:
        One :class:`Elimination` per pose, in order.

    Raises:
        ModelError: equations that are not finite (the first pose whose are).
    """
    n_p, m, n_z = C.shape
    if m == 0 or not np.all(np.isfinite(C)):
        return [eliminate(C[k], col_scale[k]) for k in range(n_p)]
    w = col_scale * _preference(n_z)
    involved = np.any(C != 0.0, axis=1)  # (P, n_z)
    out: list[Elimination | None] = [None] * n_p
    for ks in equal_rows(involved):
        cols = np.flatnonzero(involved[ks[0]])
        Cs, norms, keep = scaled_parts(C[ks][:, :, cols], w[ks][:, cols], "closure elimination")
        same = (keep == keep[0]).all(axis=1)
        for k in ks[~same]:
            out[k] = eliminate(C[k], col_scale[k])
        ks, rows = ks[same], np.flatnonzero(keep[0])
        if not ks.size:
            continue
        if not rows.size:
            for k in ks:
                out[k] = Elimination(n_z, np.arange(n_z), 0, m)
            continue
        A = Cs[same][:, rows] / norms[same][:, rows, None]
        lwork = int(dgeqp3(A[0], lwork=-1)[3][0].real)
        qrs = [_pivoted_qr(a, lwork) for a in A]
        diag = np.abs(np.diagonal(np.stack([r for r, _ in qrs]), axis1=1, axis2=2))
        ranks = numerical_ranks(diag, what="closure elimination")
        # poses of one split (slave set) together, whatever order their QR pivoted it in
        splits: dict[bytes, list[int]] = {}
        for n, (r, (_, perm)) in enumerate(zip(ranks, qrs, strict=True)):
            splits.setdefault(np.sort(perm[:r]).tobytes(), []).append(n)
        for at in map(np.array, splits.values()):
            got = _solved([qrs[n] for n in at], w[ks[at]], cols, int(ranks[at[0]]), n_z, m)
            for k, e in zip(ks[at], got, strict=True):
                out[k] = e
    return cast("list[Elimination]", out)  # every pose set above: none is dropped


def _solved(qrs: list[tuple[FloatArray, NDArray[np.int64]]], w: FloatArray,
            cols: NDArray[np.int64], rank: int, n_z: int, m: int) -> list[Elimination]:
    """The eliminations of poses of one split, from their QR factors (one pose, or many).

    Each pose's triangular solve is its own, in its pivot order; its rows and columns are
    then put in z order (a permutation), and the rest is done for all: the scaling back to
    the coordinates' sizes, the round-off cleared, ``X`` laid out.

    Args:
        qrs: the poses' QR factors (``k`` involved coordinates) and pivot orders.
        w: (G, n_z) their weighted coordinate sizes.
        cols: (k,) the involved coordinates.
        rank: their rank.
        n_z: number of coordinates.
        m: number of equations given.
    """
    parts = []
    for R, perm in qrs:
        xo = _upper_solve(R[:rank, :rank], -R[:rank, rank:])
        parts.append(xo[np.argsort(perm[:rank])][:, np.argsort(perm[rank:])])
    slaves = cols[np.sort(qrs[0][1][:rank])]
    others = cols[np.sort(qrs[0][1][rank:])]  # the same at every pose of the split
    Xo = (w[:, slaves, None] * (np.stack(parts) if len(parts) > 1 else parts[0][None])) \
        / w[:, None, others]
    ax = np.abs(Xo)
    big = np.maximum(1.0, ax.max(axis=(1, 2), initial=0.0))
    Xo[ax < (1e-14 * big)[:, None, None]] = 0.0
    is_slave = np.zeros(n_z, dtype=bool)
    is_slave[slaves] = True
    masters = np.flatnonzero(~is_slave)
    X = np.zeros((len(qrs), rank, masters.size))
    X[:, :, np.searchsorted(masters, others)] = Xo
    sl = slaves.astype(np.int64)
    return [Elimination(n_z, masters, rank, m, sl, x) for x in X]


def _preference(n_z: int) -> FloatArray:
    """(n_z,) the pivoting weights of :data:`PIVOT_PREFERENCE`."""
    return 1.0 + PIVOT_PREFERENCE * np.arange(n_z, 0, -1) / n_z


def _pivoted_qr(A: FloatArray, lwork: int | None = None) -> tuple[FloatArray, NDArray[np.int64]]:
    """``scipy.linalg.qr(A, mode="r", pivoting=True)``: the same LAPACK calls and numbers.

    Without its checks; only the upper triangle of the returned R is meaningful. ``lwork``:
    the workspace LAPACK's query gives for ``A``'s shape (None: queried here).
    """
    if lwork is None:
        lwork = int(dgeqp3(A, lwork=-1)[3][0].real)
    qr, jpvt, _, _, info = dgeqp3(A, lwork=lwork)
    if info < 0:
        raise ValueError(f"illegal value in {-info}th argument of internal geqp3")
    return qr, (jpvt - 1).astype(np.int64)


def _upper_solve(U: FloatArray, B: FloatArray) -> FloatArray:
    """``scipy.linalg.solve_triangular(U, B)`` for a C-ordered view ``U``.

    The same LAPACK call as there (the transposed lower system); U's strict lower part is
    not read.
    """
    if B.size == 0:
        return np.zeros(B.shape)
    x, info = dtrtrs(U.T, B, lower=1, trans=1, unitdiag=0)
    if info > 0:
        raise np.linalg.LinAlgError(f"singular matrix: resolution failed at diagonal {info - 1}")
    if info < 0:
        raise ValueError(f"illegal value in {-info}-th argument of internal trtrs")
    return np.asarray(x)


def null_space(C: FloatArray, col_scale: FloatArray, what: str = "null space") -> FloatArray:
    """Orthonormal (in scaled coordinates) null space of ``C``, by SVD (a rank test).

    Args:
        C: (m, n) equations.
        col_scale: (n,) characteristic size of each coordinate.
        what: what is being ranked (for the DEBUG log of :func:`pinflex.core.rank.rank`).

    Returns:
        (n, r) basis of ``{x : C x = 0}`` in unscaled coordinates.

    Raises:
        ModelError: equations that are not finite, naming ``what``
            (:func:`~pinflex.core.rank.scaled_rows`).
    """
    n = C.shape[1]
    if n == 0:
        return np.zeros((0, 0))
    if C.shape[0] == 0:
        return np.eye(n)
    Cs = scaled_rows(C, col_scale, what)
    if Cs.shape[0] == 0:
        return np.eye(n)
    r = None
    if Cs.shape[0] >= n:
        # As many equations as unknowns: usually full rank (no mechanism); the singular
        # values tell, at half the cost of the vectors (25 against 51 us for the 6-UPS's
        # 18 x 18).
        values = np.linalg.svd(Cs, compute_uv=False).astype(np.float64, copy=False)
        r = numerical_rank(values, what=what)
        if r == n:
            return np.zeros((n, 0))
    _, s, vt = np.linalg.svd(Cs, full_matrices=True)
    if r is None:
        r = numerical_rank(s, what=what)
    return vt[r:].T * col_scale[:, None]
