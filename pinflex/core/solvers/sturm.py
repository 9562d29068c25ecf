"""The Sturm check of a sparse eigensolve: no eigenvalue below the highest one found is missed.

Shift-invert Lanczos (ARPACK's eigsh) returns the pairs its Krylov subspace converged to,
and can leave out one of two close eigenvalues without a sign: the 2-PRRR meshed with 20
elements per link (480 DOFs, solved sparse) came out with 134.8165 Hz as its 4th mode and
no 134.6730 Hz at all (the pair of its two legs' modes; 2026-12-25). Sylvester's law of
inertia counts the eigenvalues of ``(K, M)`` below a shift exactly: as many as ``K -
sigma M`` has negative pivots in an ``L D L^T`` factorisation. SuperLU gives that
factorisation when it keeps to diagonal pivots in a symmetric order (``diag_pivot_thresh
= 0``, ``SymmetricMode``); the count is read only when its row and column orders agree.

The count is taken below the highest eigenvalue found by a relative margin, so that that
eigenvalue's own rounding does not enter it: :data:`MARGIN`, or :data:`ROUNDOFF_FACTOR`
times its first-order round-off estimate where that is larger
(:func:`~pinflex.core.solvers.roundoff.roundoff_estimates`). On the finely meshed links (a
2394-DOF interior), eigsh's eigenvalues are off by more than 1e-8 relative, and counts
1e-8 below them disagreed with the pairs found where 1e-6 below they all agreed (every
bundled robot's links with 100 and 400 elements); the 3T1R's full mesh with 200 elements
per link (19 186 DOFs, round-off estimate 2.9e-5 on its 6th mode) disagreed 1e-5 below
its 6th and agreed from 3e-5 below. A pair missed within the margin of the highest found
would change that frequency by less than half the margin.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pinflex.core.solvers.roundoff import roundoff_estimates
from pinflex.errors import AnalysisError

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

MARGIN = 1e-6
"""Least relative distance below the highest eigenvalue found at which the eigenvalues are
counted."""

ROUNDOFF_FACTOR = 10.0
"""The margin's multiple of the highest mode's round-off estimate (measured errors were up
to 1.04 times the estimate)."""

ATTEMPTS = 3
"""Solves of one problem, each with more pairs than the last, before a missed pair is an
error."""


def count_below(K: Any, M: Any, sigma: float) -> int | None:
    """The number of eigenvalues of ``K x = w M x`` below ``sigma`` (Sturm count).

    ``K - sigma M`` is scaled to a unit stiffness diagonal first (a congruence: the same
    count), so that a fine mesh's rotations and translations weigh alike in its pivots.

    Args:
        K: (N, N) symmetric stiffness (scipy.sparse or dense).
        M: (N, N) symmetric mass.
        sigma: the shift [rad^2/s^2, or the pencil's units].

    Returns:
        The count, or None where it cannot be read: ``K - sigma M`` singular, or SuperLU
        pivoting off the diagonal.
    """
    dk = np.abs(np.asarray(K.diagonal(), dtype=float))
    D = sp.diags(1.0 / np.sqrt(np.where(dk > 0.0, dk, 1.0)))
    A = sp.csc_matrix(D @ sp.csc_matrix(K - sigma * M) @ D)
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:  # SuperLU's "Factor is exactly singular": sigma is an eigenvalue
        return None
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    return int(np.count_nonzero(lu.U.diagonal() < 0.0))


def missed(K: Any, M: Any, w: FloatArray, V: FloatArray, known: int = 0) -> int:
    """How many eigenvalues below the highest of ``w`` (less the margin) ``w`` lacks.

    Args:
        K: (N, N) stiffness.
        M: (N, N) mass.
        w: (k,) the eigenvalues found, ascending.
        V: (N, k) their M-normalised vectors (the highest one's round-off sets the margin).
        known: eigenvalues below every one of ``w`` known without being in it (a model's
            zero-stiffness motions, whose zeros a solve removes).

    Returns:
        The number missed (0 where the count cannot be read, logged).
    """
    if not w.size or not w[-1] > 0.0:
        return 0
    ro = float(roundoff_estimates(K, M, w[-1:], V[:, -1:])[0])
    sigma = float(w[-1]) * (1.0 - max(MARGIN, min(ROUNDOFF_FACTOR * ro, 0.5)))
    count = count_below(K, M, sigma)
    if count is None:
        log.info("the sparse eigensolve's pairs could not be checked by a Sturm count at "
                 "%.6g (the factorisation pivoted or is singular)", sigma)
        return 0
    return max(0, count - known - int(np.count_nonzero(w < sigma)))


def lowest_checked(solve: Callable[[int, int], tuple[FloatArray, FloatArray]], K: Any, M: Any,
                   k: int, what: str, known: int = 0) -> tuple[FloatArray, FloatArray]:
    """The ``k`` lowest pairs of a sparse solver, none missed below the highest.

    Args:
        solve: ``(pairs, attempt) -> (w, V)``, that many lowest pairs ascending (or fewer
            where the model has fewer; ``attempt`` 0, 1, ...: a solver may start from
            another vector each time).
        K: (N, N) the stiffness the pairs are of.
        M: (N, N) the mass.
        k: pairs wanted.
        what: the problem, for the log and the error.
        known: as in :func:`missed`.

    Returns:
        (k,) eigenvalues ascending and (N, k) their vectors (fewer where ``solve`` gives
        fewer).

    Raises:
        AnalysisError: a pair still missed after :data:`ATTEMPTS` solves.
    """
    ask, m, top = k, 0, 0.0
    for attempt in range(ATTEMPTS):
        w, V = solve(ask, attempt)
        w, V = w[:k], V[:, :k]
        m = missed(K, M, w, V, known)
        if m == 0:
            return w, V
        top = float(w[-1])
        more = min(ask + m + 2, K.shape[0] - known - 1)
        log.info("%s: the sparse eigensolver missed %d eigenvalue(s) below %.6g (a Sturm "
                 "count): solved again for %d pairs", what, m, top, more)
        if more <= ask:
            break
        ask = more
    raise AnalysisError(f"{what}: the sparse eigensolver misses {m} eigenvalue(s) below "
                        f"{top:.6g} (a Sturm count) after {attempt + 1} solves")
