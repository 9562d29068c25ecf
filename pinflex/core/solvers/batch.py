"""The modal problems of many poses of one robot at once: a map's eigensolves.

``solve_many(K, M, n)`` gives what ``[solve(K[p], M[p], n, check_symmetric=False) for p]``
gives for models without mechanisms whose stiffness has a modal block (reduced links,
:func:`~pinflex.core.solvers.modal._modal_block`): the same pairs, bit for bit
(tests/test_batch.py). What stays per pose are the LAPACK and BLAS calls (the boundary
block's Cholesky factor, the two triangular solves of the standard form, its tridiagonal
reduction and eigenpairs, the back-substitution); the rest is done for all poses
together: the scaling, the blocks taken, their products with the scaling, the standard
form's modal part, the shapes laid out and normalised.

It pays on small models only (:data:`BATCH_ROWS_MAX`): the stacked arrays of larger ones
leave the cache between the batch's steps, and each pose solved alone is then faster.

A pose that leaves the common path (another block pattern, a boundary block that is not
positive definite, another number of pairs kept) is None: the caller solves it with
:func:`~pinflex.core.solvers.modal.solve`, which gives its answer or its error.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pinflex.core.groups import equal_rows
from pinflex.core.solvers.modal import (
    MODAL_BLOCK_MIN,
    Eigen,
    _blocks,
    _boundary_solve,
    _Lapack,
    _lapack,
    _scaling,
)

FloatArray = NDArray[np.float64]

__all__ = ["BATCH_ROWS_MAX", "solve_many"]

BATCH_ROWS_MAX = 80
"""Most rows of a model whose poses are solved together (:func:`pinflex.analysis.eigens`).

Measured on the development machine (2026-12-25, one BLAS thread, best of 7, 32 poses of
a map's grid, :func:`solve_many` against :func:`~pinflex.core.solvers.modal.solve` pose by
pose, a time a pose): the five-bar on 45 rows 99 against 139 us, 59 rows 165 against 198,
73 rows 222 against 250; the 6-UPS on 102 rows 465 against 394, 138 rows 805 against 597
(chunks of 2 to 8 poses: 672-738 against 616-622), 174 rows 1193 against 942."""


def solve_many(K: FloatArray, M: FloatArray, n: int) -> list[Eigen | None]:
    """:func:`~pinflex.core.solvers.modal.solve` of each of ``P`` models (see module).

    Args:
        K: (P, N, N) exactly symmetric stiffnesses, no zero-stiffness motion.
        M: (P, N, N) masses.
        n: number of modes wanted.

    Returns:
        One :class:`~pinflex.core.solvers.modal.Eigen` per pose, or None where that pose
        is to be solved alone.

    Raises:
        AnalysisError: a LAPACK failure, as ``solve`` (the first pose that has it).
    """
    n_p, N = K.shape[0], K.shape[1]
    out: list[Eigen | None] = [None] * n_p
    if n_p == 0 or N == 0:
        return out
    k = min(n, N)
    sc = _scaling(K, M)
    d = np.diagonal(K, axis1=1, axis2=2)
    modal = (np.count_nonzero(K, axis=2) == 1) & (d > 0.0)
    lapack = _lapack(K[0], M[0])
    groups = equal_rows(modal)
    for at in groups:
        mask = modal[at[0]]
        if MODAL_BLOCK_MIN <= np.count_nonzero(mask) < N:
            # all poses alike (a map's chunk, usually): their arrays as they are, not copied
            sel = slice(None) if len(groups) == 1 else at
            for p, e in zip(at, _block(K[sel], M[sel], d[sel], sc[sel], mask, k, lapack),
                            strict=True):
                out[p] = e
    return out


def _block(K: FloatArray, M: FloatArray, d: FloatArray, sc: FloatArray,
           modal: NDArray[np.bool_], k: int, lp: _Lapack) -> list[Eigen | None]:
    """``_modal_block`` of poses of one block pattern, then ``solve``'s last steps.

    Args:
        K: (G, N, N) stiffnesses.
        M: (G, N, N) masses.
        d: (G, N) the stiffnesses' diagonals.
        sc: (G, N) the scalings.
        modal: (N,) the modal rows (the same at every pose).
        k: pairs wanted.
        lp: the routines (:func:`~pinflex.core.solvers.modal._lapack`).
    """
    n_g, N = K.shape[0], K.shape[1]
    i, b = np.flatnonzero(modal), np.flatnonzero(~modal)
    Kbb, Mb, r, C = _blocks(K, M, d, sc, b, i)
    got: list[tuple[int, FloatArray, FloatArray, FloatArray]] = []  # pose, mu, X_b, Y_i
    for g in range(n_g):
        one = _boundary_solve(Kbb[g], Mb[g], r[g], C[g], k, lp)
        if one is not None and one[0].size == k:  # None: not positive definite, solve shifts
            got.append((g, *one))
    out: list[Eigen | None] = [None] * n_g
    if not got:
        return out
    at = np.array([x[0] for x in got])
    mu = np.stack([x[1] for x in got])[:, ::-1]
    V = np.empty((at.size, N, k))
    V[:, b] = np.stack([x[2] for x in got])
    V[:, i] = np.stack([x[3] for x in got]) * r[at][:, :, None]
    V = V[:, :, ::-1]
    # _pairs: modes without mass would be dropped (those poses are solved alone). Every
    # mu kept is > 0, so every omega^2 = 1 / mu is: solve's definiteness check, made on
    # them, finds nothing (the boundary block is positive definite, the modal one > 0).
    whole = (mu > 1e-14 * np.maximum(mu.max(axis=1), 1e-300)[:, None]).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # those not whole: not used
        w = 1.0 / mu  # (_pairs subtracts the shift, 0 here)
        shapes = V / np.sqrt(mu)[:, None, :] * sc[at][:, :, None]
    for n_at, g in enumerate(at):
        if whole[n_at]:
            out[g] = Eigen(w[n_at], shapes[n_at], 0)
    return out
