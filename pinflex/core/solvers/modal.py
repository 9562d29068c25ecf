"""Modal analysis: natural frequencies and mass-normalised mode shapes of ``K q = w^2 M q``.

Zero-stiffness motions (mechanisms) are known beforehand from the kinematic rank test of
:mod:`pinflex.core.assembly`; with ``r`` of them the solver computes ``n + r`` eigenpairs and
drops the ``r`` zero ones, so no threshold on small frequencies is ever used. Motions
with neither stiffness nor mass (a massless part free to spin) are projected out first.

Small models use ``scipy.linalg.eigh`` on the lowest subset; large ones use
``scipy.sparse.linalg.eigsh`` in shift-invert mode.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, NamedTuple, cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pinflex.core.solvers.sturm import lowest_checked
from pinflex.core.storage import DENSE_MAX
from pinflex.errors import AnalysisError

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)



@dataclass(frozen=True)
class Eigen:
    """Eigenpairs of the elastic modes.

    Attributes:
        omega2: (n,) squared circular frequencies [rad^2/s^2], ascending.
        shapes: (n_q, n) mass-normalised mode shapes.
        n_mechanisms: number of zero-stiffness motions dropped.
    """

    omega2: FloatArray
    shapes: FloatArray
    n_mechanisms: int

    @property
    def frequencies_hz(self) -> FloatArray:
        """Natural frequencies [Hz]."""
        return np.sqrt(np.clip(self.omega2, 0.0, None)) / (2.0 * np.pi)


def solve(
    K: sp.spmatrix | FloatArray,
    M: sp.spmatrix | FloatArray,
    n: int,
    mechanisms: FloatArray | None = None,
    dense_max: int = DENSE_MAX,
    *,
    check_symmetric: bool = True,
) -> Eigen:
    """Lowest ``n`` elastic eigenpairs.

    Args:
        K: (N, N) symmetric positive semi-definite stiffness.
        M: (N, N) symmetric positive semi-definite mass.
        n: number of elastic modes wanted (fewer are returned if the model has fewer).
        mechanisms: (N, r) basis of the null space of ``K`` (zero-stiffness motions).
        dense_max: largest N solved with dense LAPACK.
        check_symmetric: on the dense path, compare ``K`` and ``M`` with their transposes
            and solve with ``(A + A^T) / 2`` where they differ (LAPACK reads one triangle).
            False for matrices exactly symmetric by construction, as
            :func:`pinflex.core.assembly.assemble` makes them (two comparisons less a
            pose: 1105 against 1138 us a solve of the 6-UPS's 150 rows).

    Both paths remove the known mechanisms by projection (the dense one exactly, the
    sparse one from its Krylov subspace) and motions with neither stiffness nor mass.

    Raises:
        AnalysisError: the model has no elastic mode, or an indefinite stiffness.
    """
    N_dof = K.shape[0]
    mech = np.zeros((N_dof, 0)) if mechanisms is None else mechanisms
    r = mech.shape[1]
    if N_dof - r <= 0:
        raise AnalysisError("the model has no elastic mode: every motion is a mechanism")
    if N_dof <= dense_max:
        Kd = cast(sp.spmatrix, K).toarray() if sp.issparse(K) else np.asarray(K)
        Md = cast(sp.spmatrix, M).toarray() if sp.issparse(M) else np.asarray(M)
        sc = _scaling(Kd, Md)
        if not r and not check_symmetric:
            # the reduced links' block structure, scaled block by block: the same numbers
            # as scaling the whole matrices first, a third of the products (6-UPS)
            got = _modal_block(Kd, Md, min(n, N_dof), _lapack(Kd, Md), sc)
            if got is not None:
                _check_definite(got[0])
                return Eigen(got[0], got[1] * sc[:, None], 0)
        S = np.multiply.outer(sc, sc)  # exactly symmetric: K and M stay as symmetric
        Kd, Md = Kd * S, Md * S
        if check_symmetric:
            Kd, Md = _symmetric(Kd), _symmetric(Md)
        mech = mech / sc[:, None]
        basis = None
        if r:
            # Solve on the M-orthogonal complement of the mechanisms (motions with no mass
            # are simply removed): the elastic spectrum exactly, with no zero eigenvalue.
            massive, massless = _split_massless(Md, mech)
            C = np.hstack([Md @ massive, massless])
            Qf, _ = sla.qr(C, mode="full")
            basis = Qf[:, C.shape[1] :]
            Kd = _symmetric(basis.T @ Kd @ basis)
            Md = _symmetric(basis.T @ Md @ basis)
        n = min(n, Kd.shape[0])
        w, V = _dense(Kd, Md, n, modal_block=bool(r) or check_symmetric)
        _check_definite(w)
        if basis is not None:
            V = basis @ V
        return Eigen(w, V * sc[:, None], r)
    n = min(n, N_dof - r)
    _, massless = _split_massless(M, mech) if r else (None, np.zeros((N_dof, 0)))
    if massless.shape[1]:
        # One behaviour on both paths: a motion with neither stiffness nor mass is
        # removed from the problem (it has no frequency). The sparse factorisation cannot
        # take it out, so this model is solved by the dense path; said so, not silent.
        log.warning("a part with no mass can move freely (%d mass-less mechanism(s)): "
                    "removed, and the %d-DOF model solved dense", massless.shape[1], N_dof)
        return solve(K, M, n, mechanisms, dense_max=N_dof, check_symmetric=check_symmetric)

    def lowest(pairs: int, attempt: int) -> tuple[FloatArray, FloatArray]:
        w, V = _sparse(K, M, pairs + r, singular=bool(r), attempt=attempt)
        return _deflate(K, M, V, mech, pairs) if r else (w, V)

    # checked by a Sturm count: a subspace of eigsh can lack one of two close modes (the
    # 2-PRRR meshed with 20 elements per link had 134.817 Hz for 134.673, 2026-12-25)
    w, V = lowest_checked(lowest, K, M, n, f"the modes of the {N_dof}-DOF model", known=r)
    _check_definite(w)
    return Eigen(w, V, r)


def _deflate(K: sp.spmatrix, M: sp.spmatrix, V: FloatArray, mech: FloatArray, n: int
             ) -> tuple[FloatArray, FloatArray]:
    """The elastic pairs of a Krylov subspace: its part M-orthogonal to the mechanisms.

    As the dense path, the known zero-stiffness motions are projected out (not the
    lowest computed pairs dropped by position), then Rayleigh-Ritz on what is left.
    """
    Mm = M @ mech
    G = mech.T @ Mm
    W = V - mech @ np.linalg.solve(G, Mm.T @ V)  # M-orthogonal to every mechanism
    Mw = W.T @ (M @ W)
    mu, U = np.linalg.eigh(0.5 * (Mw + Mw.T))
    keep = mu > 1e-10 * max(float(mu.max()), 1e-300)
    B = W @ (U[:, keep] / np.sqrt(mu[keep]))  # M-orthonormal basis of the elastic part
    Kb = B.T @ (K @ B)
    w, Q = np.linalg.eigh(0.5 * (Kb + Kb.T))
    k = min(n, w.size)
    return w[:k], B @ Q[:, :k]


def _check_definite(w: FloatArray) -> None:
    """An eigenvalue below zero (beyond round-off) is an indefinite stiffness: refused.

    It cannot come from beams, rigid bodies and joint springs >= 0; it comes from a
    super-element file whose stiffness is not positive semi-definite (or numbers that
    overflow). Round-off negatives are reported as 0 Hz with a warning, never silently.
    """
    if not w.size:
        return
    scale = max(float(np.abs(w).max()), 1e-300)
    bad = (w < -1e-8 * scale).nonzero()[0]
    if bad.size:
        raise AnalysisError(
            f"the stiffness matrix is indefinite: eigenvalue omega^2 = {w[bad[0]]:.6g} "
            f"rad^2/s^2 < 0 (mode {bad[0] + 1}); check super-element stiffness files"
        )
    tiny = (w < 0.0).nonzero()[0]
    if tiny.size:
        log.warning("%d eigenvalue(s) slightly below zero (round-off, >= %.3g rad^2/s^2) "
                    "reported as 0 Hz", tiny.size, float(w.min()))


def _split_massless(M: sp.spmatrix | FloatArray, mech: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Split a mechanism basis into motions that carry mass and motions that do not."""
    Q, _ = np.linalg.qr(mech)
    Mq = Q.T @ (M @ Q)
    Mq = 0.5 * (Mq + Mq.T)
    mu, U = np.linalg.eigh(Mq)
    scale = max(float(abs(M.diagonal()).max()), 1e-300)
    massless = mu <= 1e-12 * scale
    return Q @ U[:, ~massless], Q @ U[:, massless]


def _scaling(K: FloatArray, M: FloatArray) -> FloatArray:
    """(..., N) symmetric diagonal scaling to a unit mass diagonal, of (..., N, N) models.

    Robots mix tonne platforms with gram parts, metres with radians: scaling keeps
    LAPACK's accuracy on the low modes. A leading axis of poses (a map's chunk,
    :mod:`pinflex.core.solvers.batch`) gives each pose its own, the same numbers.
    """
    dm = np.abs(np.diagonal(M, axis1=-2, axis2=-1))
    dk = np.abs(np.diagonal(K, axis1=-2, axis2=-1))
    big_m = np.maximum(dm.max(axis=-1, keepdims=True), 1e-300)
    big_k = np.maximum(dk.max(axis=-1, keepdims=True), 1e-300)
    d = np.where(dm > 1e-14 * big_m, dm, np.where(dk > 0, dk / big_k, 1.0))
    return 1.0 / np.sqrt(d)


def _symmetric(A: FloatArray) -> FloatArray:
    """``A`` if it is exactly symmetric (an assembled model is), else ``(A + A^T) / 2``."""
    return A if np.array_equal(A, A.T) else 0.5 * (A + A.T)


def _dense(K: FloatArray, M: FloatArray, k: int, modal_block: bool = True
           ) -> tuple[FloatArray, FloatArray]:
    """Lowest ``k`` eigenpairs, computed as the largest of ``M v = mu (K + s M) v``.

    Factoring the stiffness rather than the mass (what shift-invert Lanczos does) makes
    the low frequencies accurate relative to themselves, not to the highest frequency of
    the model: with a 654-tonne part on gram-scale beam nodes, the direct form lost four
    digits on mode 1, this one keeps them. It also accepts a singular mass.

    LAPACK's steps, called directly: ``K + s M = L L^T`` (potrf), the standard form
    ``L^-1 M L^-T`` (sygst), its ``k`` largest pairs (:func:`_largest`), ``v = L^-T y``
    (trtrs). What ``scipy.linalg.eigh(..., driver="gvx")`` does, without its wrapper
    (10.8 M against 11.3 M instructions, callgrind, on the 6-UPS's 150-DOF model) and
    with a faster subset of eigenpairs. A stiffness with a diagonal block (reduced links'
    modal coordinates) is factored from its other rows only (:func:`_modal_block`;
    ``modal_block=False``: that path was already tried).
    """
    N = K.shape[0]
    k = min(k, N)
    lapack = _lapack(K, M)
    split = _modal_block(K, M, k, lapack) if modal_block else None
    if split is not None:
        return split
    potrf, sygst, trtrs = lapack.potrf, lapack.sygst, lapack.trtrs
    s = 0.0
    for _ in range(3):
        L, info = potrf(K if s == 0.0 else K + s * M, lower=1, clean=1)
        if info == 0:
            break
        s = _shift(K, M) if s == 0.0 else 1e3 * s
    else:
        raise AnalysisError(
            "the stiffness and mass matrices are both singular in some direction: a part "
            "with no mass can move freely (give it mass or lock the joint)"
        )
    C, info = sygst(M, L, itype=1, lower=1)
    _lapack_ok(info, "sygst")
    w, Y = _largest(C, k, lapack)
    V, info = trtrs(L, Y, lower=1, trans=1)
    _lapack_ok(info, "trtrs")
    return _pairs(w, V, s)


class _Lapack(NamedTuple):
    """The LAPACK routines of the dense path, for the matrices' type (one lookup)."""

    potrf: Any
    sygst: Any
    trtrs: Any
    syevr: Any
    sytrd: Any
    sterf: Any
    stein: Any
    ormqr: Any
    trsm: Any


def _lapack(K: FloatArray, M: FloatArray) -> _Lapack:
    funcs = [*sla.get_lapack_funcs(_Lapack._fields[:-1], (K, M)),
             sla.get_blas_funcs("trsm", (K, M))]  # trsm is BLAS
    return _Lapack(*funcs)


SYTRD_BLOCKED_MIN = 64
"""Fewest rows for which the tridiagonal reduction is given a blocked workspace: below,
LAPACK's unblocked form is faster, above the blocked one (one BLAS thread, timed on the
development machine: 41 against 41-48 us at 53 rows, 99 against 88 us at 80, 447 against
338 us at 150)."""

SYTRD_BLOCK = 8
"""Columns per block of the blocked tridiagonal reduction (its workspace is this many
columns wide, which sets LAPACK's block size): best or within 2 % of the best from 59 to
450 rows on the development machine (OpenBLAS, one thread), where LAPACK's own choice
(32) took 5-21 % longer (279 against 326 us at 138 rows, 1946 against 2126 at 300, 5976
against 6249 at 450)."""

_ULP = float(np.finfo(np.float64).eps)
_SAFMIN = float(np.finfo(np.float64).tiny)


def _largest(C: FloatArray, k: int, lapack: _Lapack) -> tuple[FloatArray, FloatArray]:
    """The ``k`` largest eigenpairs of a symmetric ``C`` (its lower triangle is read).

    What LAPACK's syevr does for a subset, with the eigenvalues found otherwise: the
    tridiagonal form ``T = Q^T C Q`` (sytrd), then syevr bisects for each wanted eigenvalue
    (stebz), inverse-iterates for its vector (stein) and multiplies by ``Q`` (ormtr). Here
    all eigenvalues of ``T`` come from the root-free QR iteration (sterf), which on the
    robots' standard forms is cheaper than bisecting for the wanted ones (53 rows: all 53 in
    40-52 us, 10 by bisection in 162 us), then the same stein, and ``Q`` applied by ormqr
    (scipy has no ormtr; ``Q``'s reflectors below the subdiagonal are a QR factor's). Both
    find the eigenvalues to ``eps ||T||`` absolutely. Measured on the user-meshed robots'
    standard forms (one BLAS thread, best of 7, three rounds in turn): five-bar map pose (53
    rows, 6 pairs) 210 -> 134 us, 6-UPS pose (150 rows, 10 pairs) 1347-1429 -> 986-990 us
    (of which the tridiagonal reduction, blocked, is 480 us). Frequencies within 1e-13 of
    syevr's (relative, 8 modes of every bundled robot with three option sets); vectors as
    close as the modes' separation allows (a repeated frequency's basis is any).

    stein is told that ``T`` is one block, which holds when no off-diagonal is negligible
    by stebz's own test (a repeated eigenvalue need not split it in rounding; stein then
    keeps the pair orthogonal, as inside syevr). Where one is (a matrix of decoupled parts,
    or a repeated eigenvalue that split it) or stein does not converge, syevr itself is
    called.

    Args:
        C: (N, N) symmetric, lower triangle significant.
        k: number of pairs, 1 <= k <= N.
        lapack: the routines, from :func:`_lapack`.

    Returns:
        (m,) eigenvalues ascending and (N, m) orthonormal eigenvectors, m <= k.
    """
    N = C.shape[0]
    if N > 1:
        lwork = SYTRD_BLOCK * N if N >= SYTRD_BLOCKED_MIN else N
        c, d, e, tau, info = lapack.sytrd(C, lower=1, lwork=lwork)
        _lapack_ok(info, "sytrd")
        if not np.any(e * e <= np.abs(d[1:] * d[:-1]) * (_ULP * _ULP) + _SAFMIN):
            vals, info = lapack.sterf(d, e)
            if info == 0:
                w = vals[N - k:]
                iblock = np.ones(N, dtype=np.int32)
                isplit = np.zeros(N, dtype=np.int32)
                isplit[0] = N
                Z, info = lapack.stein(d, e, w, iblock, isplit)
                if info == 0:
                    Y = np.empty((N, k))
                    Y[0] = Z[0, :k]
                    Y[1:], _, info = lapack.ormqr("L", "N", c[1:, : N - 1], tau, Z[1:, :k],
                                                 lwork=max(1, 64 * k))
                    _lapack_ok(info, "ormqr")
                    return w, Y
        log.debug("tridiagonal of %d rows splits or stein did not converge: syevr", N)
    w, Y, m, _, info = lapack.syevr(C, compute_v=1, range="I", il=N - k + 1, iu=N, lower=1)
    _lapack_ok(info, "syevr")
    return w[:m], Y[:, :m]


def _pairs(mu: FloatArray, V: FloatArray, s: float) -> tuple[FloatArray, FloatArray]:
    """``omega^2`` ascending and mass-normalised shapes from the largest ``mu`` (ascending).

    ``V = L^-T Y``, ``Y`` the orthonormal eigenvectors of ``C = L^-1 M L^-T``, so
    ``V^T M V = Y^T C Y = diag(mu)``: each shape's mass norm is ``sqrt(mu)``, known
    without a product by ``M`` (on the 6-UPS's 150 rows that product was 1.1 % of a
    pose's instructions: 21.57 against 21.33 M, callgrind). To round-off: on the bundled
    robots (8 modes, four option sets) the diagonal of ``V^T M V`` is 1 within 2.7e-13
    (1.6e-15 when computed), as close as its off-diagonal is to 0 either way (1.2e-13;
    tests/test_invariants.py).
    """
    mu, V = mu[::-1], V[:, ::-1]
    keep = mu > 1e-14 * max(float(mu.max()), 1e-300)
    mu = mu[keep]
    return 1.0 / mu - s, V[:, keep] / np.sqrt(mu)


MODAL_BLOCK_MIN = 8
"""Fewest rows of ``K`` with a diagonal only (modal coordinates) for :func:`_modal_block`."""


def _modal_block(K: FloatArray, M: FloatArray, k: int, lapack: _Lapack,
                 sc: FloatArray | None = None) -> tuple[FloatArray, FloatArray] | None:
    """:func:`_dense` for a stiffness with a diagonal block: the reduced links' modes.

    A Craig-Bampton link's fixed-interface coordinates ``i`` have ``K_ii = diag(omega^2)``
    and no stiffness coupling (exactly: :mod:`pinflex.core.families` removes the
    rounding), so ``K = diag(K_bb, D)`` up to a permutation and its Cholesky factor is
    ``diag(L_b, D^1/2)``. The standard form is then made from the boundary block
    alone: ``L_b^-1 M_bb L_b^-T`` (triangular solves on ``n_b`` rows), ``D^-1/2 M_ib L_b^-T`` and
    ``D^-1/2 M_ii D^-1/2``; ``potrf`` and ``sygst`` of the whole model, most of the work
    besides the tridiagonal reduction, are not done. The same problem, the same pairs to
    rounding. None where ``K`` has no such block (or is all of it) or ``K_bb`` is
    singular (then :func:`_dense` shifts).

    ``sc``: (N,) the symmetric scaling of :func:`_scaling`, applied to the blocks taken
    (``K`` and ``M`` unscaled); each entry is multiplied by the same ``sc_p sc_q`` as
    ``K * outer(sc, sc)`` would, so the pairs are those of the scaled matrices bit for
    bit, in the scaled coordinates.
    """
    N = K.shape[0]
    d = K.diagonal()
    modal = (np.count_nonzero(K, axis=1) == 1) & (d > 0.0)
    if not MODAL_BLOCK_MIN <= np.count_nonzero(modal) < N:
        return None
    i, b = modal.nonzero()[0], (~modal).nonzero()[0]
    Kbb, Mb, r, C = _blocks(K, M, d, sc, b, i)
    got = _boundary_solve(Kbb, Mb, r, C, k, lapack)
    if got is None:
        return None
    w, Xb, Yi = got
    V = np.empty((N, w.size))
    V[b] = Xb
    V[i] = Yi * r[:, None]
    return _pairs(w, V, 0.0)


def _blocks(K: FloatArray, M: FloatArray, d: FloatArray, sc: FloatArray | None,
            b: NDArray[np.intp], i: NDArray[np.intp]
            ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The blocks :func:`_boundary_solve` starts from, of one model or of a stack of them.

    Args:
        K: (..., N, N) stiffnesses (unscaled).
        M: (..., N, N) masses.
        d: (..., N) the stiffnesses' diagonals.
        sc: (..., N) the scalings of :func:`_scaling`, or None (unscaled).
        b: the boundary rows, ascending (alike for the stack).
        i: the modal rows, ascending.

    Returns:
        ``K_bb``, the boundary rows of ``M`` (boundary columns first), ``D^-1/2`` of the
        modal rows, and the standard form's buffer with its modal block set: scaled
        entries multiplied by the same ``sc_p sc_q`` as ``K * outer(sc, sc)`` would.
    """
    nb = b.size
    order = np.concatenate([b, i])  # the boundary rows first, as C is laid out
    # blocks by take (rows, then columns): a third of the cost of np.ix_ indexing for one
    # model, and of fancy indexing for a stack
    Kbb, Mb = K.take(b, -2).take(b, -1), M.take(b, -2).take(order, -1)
    Mii, di = M.take(i, -2).take(i, -1), d.take(i, -1)
    if sc is not None:  # (take, not sc[..., b]: a quarter of its cost on one model)
        sb, si = sc.take(b, -1), sc.take(i, -1)
        Kbb = Kbb * (sb[..., :, None] * sb[..., None, :])
        Mb = Mb * (sb[..., :, None] * sc.take(order, -1)[..., None, :])
        Mii = Mii * (si[..., :, None] * si[..., None, :])
        di = di * (si * si)
    r = 1.0 / np.sqrt(di)
    C = np.empty(K.shape)  # _largest reads the lower triangle (the upper is left as is)
    C[..., nb:, nb:] = Mii * (r[..., :, None] * r[..., None, :])
    return Kbb, Mb, r, C


def _boundary_solve(Kbb: FloatArray, Mb: FloatArray, r: FloatArray, C: FloatArray, k: int,
                   lapack: _Lapack) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """One model's LAPACK steps of :func:`_modal_block`, from its blocks.

    Shared by the one-pose path and a map's chunk (:mod:`pinflex.core.solvers.batch`,
    which takes the blocks of all its poses at once).

    Args:
        Kbb: (nb, nb) the (scaled) boundary stiffness.
        Mb: (nb, N) the (scaled) boundary rows of the mass, boundary columns first.
        r: (N - nb,) ``D^-1/2`` of the modal rows.
        C: (N, N) the standard form's buffer, its modal block ``C[nb:, nb:]`` set; its
            boundary columns are written here.
        k: pairs wanted.
        lapack: the routines (:func:`_lapack`).

    Returns:
        The largest ``mu`` of the standard form (ascending, at most ``k``), and their
        vectors' boundary rows ``L_b^-T Y_b`` and modal rows ``Y_i`` (unscaled by ``r``);
        None where ``K_bb`` is not positive definite.
    """
    nb = Kbb.shape[0]
    Lb, info = lapack.potrf(Kbb, lower=1, clean=1)
    if info != 0:
        return None
    # the standard form's boundary columns by two triangular solves (BLAS trsm): first
    # W^T = M_b.^T L_b^-T, then C_bb = L_b^-1 (W^T)_b = L_b^-1 M_bb L_b^-T; sygst and a
    # trtrs did the same in 155 us against 106 on the 6-UPS's 78 boundary rows (one
    # BLAS thread), the same standard form to 5e-21 of its largest entry
    Wt = lapack.trsm(1.0, Lb, Mb.T, side=1, lower=1, trans_a=1)  # (N, nb) M_.b L_b^-T
    C[:nb, :nb] = lapack.trsm(1.0, Lb, Wt[:nb], lower=1)
    C[nb:, :nb] = Wt[nb:] * r[:, None]
    mu, Y = _largest(C, k, lapack)
    Xb, info = lapack.trtrs(Lb, Y[:nb], lower=1, trans=1)
    _lapack_ok(info, "trtrs")
    return mu, Xb, Y[nb:]


def _lapack_ok(info: int, what: str) -> None:
    if info != 0:
        raise AnalysisError(f"the dense eigensolver failed in LAPACK {what} (info = {info}): "
                            f"the matrices are not finite or not symmetric")


def _shift(K: FloatArray | sp.spmatrix, M: FloatArray | sp.spmatrix) -> float:
    kd = abs(K.diagonal()).max()
    md = abs(M.diagonal()).max()
    return float(1e-6 * kd / md) if md > 0 else 1.0


def _scaled(A: Any, scale: FloatArray) -> sp.csc_matrix:
    """``diag(scale) A diag(scale)`` as a new CSC matrix, entry by entry (O(nnz)).

    Two sparse products with ``scipy.sparse.diags`` took 1.0 ms on the five-bar's 477-DOF
    full mesh, a sixth of its solve.
    """
    C = sp.csc_matrix(A, dtype=float, copy=True)
    cols = np.repeat(np.arange(C.shape[1]), np.diff(C.indptr))
    C.data *= scale[C.indices] * scale[cols]
    return C


def _sparse(K: sp.spmatrix, M: sp.spmatrix, k: int, singular: bool = True, attempt: int = 0
            ) -> tuple[FloatArray, FloatArray]:
    """The ``k`` lowest pairs by shift-invert Lanczos (ARPACK).

    ``singular``: the stiffness has zero-stiffness motions (mechanisms), so the pencil is
    shifted by :func:`_shift`; otherwise ``K`` itself is factored (no shift), and shifted
    only if that factorisation finds it singular in rounding (logged), as the dense path
    factors ``K`` and shifts only where that fails (:func:`_dense`). The shift, a
    millionth of the stiffest diagonal entry over the heaviest, lies far above the lowest
    eigenvalues of a finely meshed link (5e9 against 8e4 rad^2/s^2, the five-bar with 1000
    elements per link): unshifted, that full mesh took 152 against 1443 ms, within 1.4e-5
    of the converged answer against 7.4e-5 (measured, 2026-12-24).

    ``attempt``: the seed of the start vector (0 first; another for each solve again of
    :func:`pinflex.core.solvers.sturm.lowest_checked`, which :func:`solve` checks these
    pairs with).
    """
    # Scaled to a unit stiffness diagonal, D K D and D M D (the same pairs, shapes D x):
    # a fine mesh's rotations and translations then weigh alike in the factorisation.
    # Measured against the converged frequencies of the full meshes (largest error of 8
    # modes, 2026-12-24): the 3T1R with 200 and 400 elements per link 6.6e-4 -> 3.3e-5 and
    # 3.7e-3 -> 7.6e-4, the five-bar with 1000 and 2000 1.4e-5 -> 2.6e-6 and 1.2e-4 ->
    # 8.7e-5, the 6-UPS with 1000 2.4e-5 -> 1.2e-5; the 2-PRRR with 1000 (shifted: it has
    # mechanisms) 2.9e-6 -> 1.1e-5. Beyond the 3T1R's, these move with the last digits
    # (scaled by sparse products instead, they read 3.9e-6, 3.2e-5, 1.4e-5 and 3.7e-6).
    dk = np.asarray(K.diagonal(), dtype=float)
    scale = 1.0 / np.sqrt(np.where(dk > 0.0, dk, 1.0))
    Kc, Mc = _scaled(K, scale), _scaled(M, scale)
    s = _shift(Kc, Mc) if singular else 0.0

    # A seeded random start (ARPACK's own is unseeded): the same model gives the same
    # digits at every run (it differed by up to 2e-8 on a low mode); random, not a
    # constant vector, which a symmetric robot's antisymmetric modes are orthogonal to.
    # Another seed for each solve again (``attempt``: sturm.lowest_checked).
    v0 = np.random.default_rng(attempt).standard_normal(K.shape[0])
    while True:
        try:
            w, V = spla.eigsh(Kc, k=k, M=Mc, sigma=-s, which="LM", v0=v0)
            break
        except spla.ArpackNoConvergence as exc:
            raise AnalysisError(f"the sparse eigensolver failed: {exc}") from exc
        except RuntimeError as exc:  # SuperLU's "Factor is exactly singular", or ARPACK's
            if s != 0.0 or "singular" not in str(exc):
                raise AnalysisError(f"the sparse eigensolver failed: {exc}") from exc
            log.info("the stiffness is singular in rounding (%s): solved shifted", exc)
            s = _shift(Kc, Mc)
    order = np.argsort(w)
    return w[order], scale[:, None] * V[:, order]
