"""Craig-Bampton families of meshed links: every fixed-interface mode, sliceable.

A link's family is its Craig-Bampton reduction onto its attachment nodes with all its
fixed-interface modes (the first :data:`FAMILY_MAX` for a finely meshed link), in
ascending frequency, so keeping the first ``k`` modes is taking a leading block
(:func:`truncate`). With it comes the data of the error bound
(:class:`~pinflex.core.structure.LinkReduction`) that :mod:`pinflex.core.autoreduce` uses.
From a family's whole spectrum (or, for a finely meshed link, from its first modes and
the sums over its whole spectrum that ``K_ii`` solves give), :func:`residual_model` keeps
fewer modes and residual vectors (the interior's static response to the inertia the kept
modes leave) instead.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Hashable, MutableMapping
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pinflex.core.chains import boundary_block
from pinflex.core.reduction import symmetric_part
from pinflex.core.solvers.sturm import lowest_checked
from pinflex.core.storage import DENSE_MAX
from pinflex.core.structure import Beam, LinkReduction, SpectrumTail, evolve
from pinflex.errors import AnalysisError, ModelError

FloatArray = NDArray[np.float64]

FAMILY_MAX = 48
"""Fixed-interface modes computed for a link whose interior has more than
:data:`~pinflex.core.storage.DENSE_MAX` DOFs (a finely meshed link): the first
``FAMILY_MAX`` by sparse shift-invert, the next one giving the cut of the error bound.
Smaller links get every fixed-interface mode (dense)."""


def craig_bampton_family(
    K: Any, M: Any, boundary: list[int],
    cache: MutableMapping[Any, Any] | None = None,
    lengths: FloatArray | None = None,
    inputs: Hashable | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, LinkReduction]:
    """Craig-Bampton reduction with every fixed-interface mode, sliceable to fewer.

    The reduced DOFs are the boundary DOFs then the fixed-interface modes in ascending
    frequency, so keeping the first ``k`` modes is taking the leading block.

    Args:
        K: (n, n) link stiffness in its local axes (dense, or scipy.sparse above
            :data:`~pinflex.core.storage.DENSE_MAX` DOFs).
        M: (n, n) link mass.
        boundary: (nb,) boundary DOF indices (attachment nodes' 6 DOFs each).
        cache: the caller's cache (a Robot's): equal links (same ``K``, ``M`` and
            boundary, compared by a digest of their bytes) share one reduction, whose
            arrays are then read-only.
        lengths: (m - 1,) for a straight chain of two-node elements along its local x
            axis, its elements' lengths [m], the boundary being whole nodes: the boundary
            block of ``Kr`` is then condensed by flexibilities
            (:func:`pinflex.core.chains.chain_condensation`), which does not lose digits
            as the mesh is refined; None: ``Psi^T K Psi``.
        inputs: what ``K`` and ``M`` are made from, as a value key (equal keys, equal
            matrices: :func:`~pinflex.core.assembly.links.link_matrices_key`): the cache
            is keyed by it instead of a digest of their bytes (45 us for a 66-DOF link,
            a hexapod one-off's 12 legs 0.5 ms).

    Returns:
        ``(Kr, Mr, T, reduction)``: (nb + ni, nb + ni) reduced matrices, the (n, nb + ni)
        transformation, and the error-estimate data.

    Raises:
        AnalysisError: the boundary does not restrain the link's rigid motions.
    """
    if sp.issparse(K) and K.shape[0] - len(boundary) <= DENSE_MAX:
        # just above DENSE_MAX DOFs, a link's interior is not: the dense family
        K, M = (cast(Any, A).toarray() for A in (K, M))
    if cache is not None:
        big = K.shape[0] - len(boundary) > DENSE_MAX
        Kc: Any
        Mc: Any
        if big:  # digest the banded matrices' nonzeros, not 10^8 dense entries
            Kc, Mc = sp.csr_matrix(K), sp.csr_matrix(M)
            parts = [Kc.data, Kc.indices, Kc.indptr, Mc.data, Mc.indices, Mc.indptr]
        else:
            Kc, Mc = np.ascontiguousarray(K, dtype=float), np.ascontiguousarray(M, dtype=float)
            parts = [Kc, Mc]
        which: Hashable
        if inputs is not None:
            which = ("made from", inputs)
        else:
            # sha256: the processors' SHA instructions make it the fastest digest of
            # hashlib here (31 against blake2b's 49 us for a 66x66 link matrix); a cache
            # key, not a signature
            h = hashlib.sha256()
            for x in parts:
                h.update(np.ascontiguousarray(x).data)
            which = h.digest()  # equal matrices: equal elements
        key = ("craig-bampton family", big, K.shape, tuple(int(x) for x in boundary),
               lengths is not None, which)
        hit = cache.get(key)
        if hit is None:
            hit = craig_bampton_family(Kc, Mc, boundary, lengths=lengths)
            red = hit[3]
            tail = () if red.tail is None else (red.tail.H1, red.tail.H2, red.tail.P1,
                                                red.tail.P2, red.tail.P3)
            for arr in (*hit[:3], red.omega2, red.G, red.C, *tail,
                        *(() if red.static is None else (red.static,))):
                arr.flags.writeable = False
            cache[key] = hit
        return cast("tuple[FloatArray, FloatArray, FloatArray, LinkReduction]", hit)
    n = K.shape[0]
    b = np.asarray(boundary, dtype=np.int64)
    i = np.setdiff1d(np.arange(n), b)
    if i.size > DENSE_MAX:
        return _family_sparse(K, M, b, i, lengths)
    Kii, Kib = K[np.ix_(i, i)], K[np.ix_(i, b)]
    Mii, Mib = M[np.ix_(i, i)], M[np.ix_(i, b)]
    try:
        fac = sla.cho_factor(Kii)
    except np.linalg.LinAlgError:
        raise AnalysisError("a link's interior stiffness is not positive definite (its "
                            "attachment nodes do not restrain its rigid motions)") from None
    psi = -sla.cho_solve(fac, Kib)
    w2, phi = sla.eigh(Kii, Mii)
    B = Mii @ psi + Mib
    return _reduced(K, M, b, i, psi, phi, B, sla.cho_solve(fac, B), w2, float("inf"),
                    guyan=boundary_block(K, lengths, b))


def _family_sparse(K: Any, M: Any, b: NDArray[np.int64], i: NDArray[np.int64],
                   lengths: FloatArray | None = None
                   ) -> tuple[FloatArray, FloatArray, FloatArray, LinkReduction]:
    """:func:`craig_bampton_family` of a large link: sparse LU, the first modes by eigsh.

    A dense eigendecomposition of a 12 000-DOF interior (2 000 elements) takes minutes and
    gigabytes; its matrices are banded, so a sparse LU and shift-invert Lanczos give the
    static modes and the first :data:`FAMILY_MAX` fixed-interface modes in a fraction of
    a second. The error bound uses the next eigenvalue as its cut; the residual vectors
    (:func:`residual_model`) use the sums over the whole spectrum that one more solve gives.
    ``lengths``: as in :func:`craig_bampton_family`.
    """
    Ks, Ms, Kii, Mii, Mib, lu, psi = _sparse_interior(K, M, b, i)
    k = min(FAMILY_MAX, i.size - 2)
    w2, phi = _lowest(Kii, Mii, lu, k + 1)
    cut, w2, phi = float(w2[k]), w2[:k], phi[:, :k]
    B = Mii @ psi + Mib
    KiiB = lu.solve(B)
    # the residual vectors' forms over the whole spectrum, from one solve more, and the
    # share of the modes at hand (SpectrumTail)
    MKB = Mii @ KiiB
    S2 = lu.solve(MKB)
    MPhi = Mii @ phi
    tail = SpectrumTail(H1=symmetric_part(KiiB.T @ MKB), H2=symmetric_part(MKB.T @ S2),
                        P1=MPhi.T @ KiiB, P2=symmetric_part(phi.T @ MPhi), P3=MPhi.T @ S2)
    static = np.zeros((K.shape[0], b.size))
    static[i] = KiiB
    return _reduced(Ks, Ms, b, i, psi, phi, B, KiiB, w2, cut, tail, static,
                    boundary_block(K, lengths, b))


def _sparse_interior(K: Any, M: Any, b: NDArray[np.int64], i: NDArray[np.int64]
                     ) -> tuple[Any, Any, Any, Any, FloatArray, Any, FloatArray]:
    """A large link's interior blocks and the LU of ``K_ii``: what its sparse reductions use.

    Returns:
        ``(K, M)`` as CSR, ``K_ii`` and ``M_ii`` (CSC), ``M_ib`` (dense), the LU of
        ``K_ii``, and the static modes ``psi = -K_ii^-1 K_ib``.

    Raises:
        AnalysisError: ``K_ii`` is singular (the boundary does not restrain the link).
    """
    Ks, Ms = sp.csr_matrix(K), sp.csr_matrix(M)
    Kii, Mii = Ks[i][:, i].tocsc(), Ms[i][:, i].tocsc()
    Kib, Mib = Ks[i][:, b].toarray(), Ms[i][:, b].toarray()
    try:
        lu = spla.splu(Kii)
    except RuntimeError:  # scipy's "Factor is exactly singular"
        raise AnalysisError("a link's interior stiffness is singular (its attachment nodes "
                            "do not restrain its rigid motions)") from None
    return Ks, Ms, Kii, Mii, Mib, lu, -lu.solve(Kib)


def _lowest(Kii: Any, Mii: Any, lu: Any, k: int) -> tuple[FloatArray, FloatArray]:
    """The ``k`` lowest fixed-interface pairs of a large interior, ascending, M-normalised.

    Shift-invert Lanczos about 0 with the LU of ``K_ii`` (from :func:`_sparse_interior`),
    checked by a Sturm count (:mod:`pinflex.core.solvers.sturm`).
    """
    inv = spla.LinearOperator(Kii.shape, matvec=lu.solve, dtype=float)

    def lowest(pairs: int, attempt: int) -> tuple[FloatArray, FloatArray]:
        # seeded: the same digits each run (another seed for each solve again)
        v0 = np.random.default_rng(attempt).standard_normal(Kii.shape[0])
        w2, phi = spla.eigsh(Kii, k=pairs, M=Mii, sigma=0.0, OPinv=inv, v0=v0)
        order = np.argsort(w2)
        return w2[order], phi[:, order]

    # checked by a Sturm count: a link's modes come in close pairs (its two bending
    # planes), of which eigsh can leave one out
    w2, phi = lowest_checked(lowest, Kii, Mii, k, "a link's fixed-interface modes")
    return w2, phi / np.sqrt(np.einsum("ij,ij->j", phi, Mii @ phi))[None, :]


def _reduced(K: Any, M: Any, b: NDArray[np.int64], i: NDArray[np.int64], psi: FloatArray,
             phi: FloatArray, B: FloatArray, KiiB: FloatArray, w2: FloatArray, cut: float,
             tail: SpectrumTail | None = None, static: FloatArray | None = None,
             guyan: FloatArray | None = None
             ) -> tuple[FloatArray, FloatArray, FloatArray, LinkReduction]:
    """The family's matrices from its static modes ``psi`` and fixed-interface modes ``phi``.

    ``B = M_ii psi + M_ib`` and ``KiiB = K_ii^-1 B`` give the error-estimate data (with
    ``tail`` and ``static`` of :class:`~pinflex.core.structure.LinkReduction` for a family
    with only its first modes). The
    boundary-modal coupling of ``Kr`` and the off-diagonal of its modal block vanish in
    theory: their rounding is removed, so that the solver sees a modal block that is
    exactly diagonal (:func:`pinflex.core.solvers.modal._dense` uses it). ``guyan``: the
    boundary block computed otherwise (:func:`pinflex.core.chains.chain_condensation`),
    which replaces that of the product.
    """
    n, nb, k = K.shape[0], b.size, phi.shape[1]
    T = np.zeros((n, nb + k))
    T[b, np.arange(nb)] = 1.0
    T[np.ix_(i, np.arange(nb))] = psi
    T[np.ix_(i, nb + np.arange(k))] = phi
    Kr = T.T @ (K @ T)
    Mr = T.T @ (M @ T)
    Kr = symmetric_part(Kr)
    Mr = symmetric_part(Mr)
    Kr[:nb, nb:] = 0.0
    Kr[nb:, :nb] = 0.0
    Kr[nb:, nb:] = np.diag(np.diag(Kr[nb:, nb:]))
    if guyan is not None:
        Kr[:nb, :nb] = guyan
    G = B.T @ KiiB
    red = LinkReduction(omega2=w2, cut=cut, G=symmetric_part(G), C=phi.T @ B, tail=tail,
                        static=static)
    return Kr, Mr, T, red


def reduction_of(K: Any, M: Any, boundary: list[int], T: FloatArray) -> LinkReduction:
    """The error-estimate data of a Craig-Bampton reduction already made.

    Args:
        K: (n, n) the link's stiffness in its local axes (dense, or scipy.sparse for a
            finely meshed link: its next fixed-interface eigenvalue, the cut, by sparse
            shift-invert instead of the whole spectrum).
        M: (n, n) the link's mass.
        boundary: (nb,) boundary DOFs, in the order of ``T``'s first columns.
        T: (n, nb + k) the reduction's transformation (static modes, then the k
            mass-normalised fixed-interface modes in ascending frequency).
    """
    n = K.shape[0]
    b = np.asarray(boundary, dtype=np.int64)
    i = np.setdiff1d(np.arange(n), b)
    psi, phi = T[i, : b.size], T[i, b.size :]
    k = phi.shape[1]
    if sp.issparse(K) and k + 2 <= i.size:
        _, _, Kii, Mii, Mib, lu, _ = _sparse_interior(K, M, b, i)
        B = Mii @ psi + Mib
        w2 = _lowest(Kii, Mii, lu, k + 1)[0]
        return LinkReduction(omega2=w2[:k], cut=float(w2[k]),
                             G=symmetric_part(B.T @ lu.solve(B)), C=phi.T @ B)
    K, M = (A.toarray() if sp.issparse(A) else A for A in (K, M))
    Kii, Mii = K[np.ix_(i, i)], M[np.ix_(i, i)]
    B = Mii @ psi + M[np.ix_(i, b)]
    G = B.T @ sla.cho_solve(sla.cho_factor(Kii), B)
    spectrum = sla.eigh(Kii, Mii, eigvals_only=True)
    cut = float(spectrum[k]) if k < spectrum.size else float("inf")
    return LinkReduction(omega2=spectrum[:k], cut=cut, G=symmetric_part(G), C=phi.T @ B)


def n_boundary(b: Beam) -> int:
    """Number of boundary DOFs of a reduced link (6 per node kept)."""
    return 6 * b.nodes.shape[0]


def truncate(b: Beam, k: int,
             memo: dict[tuple[int, ...], tuple[Any, ...]] | None = None) -> Beam:
    """A reduced link keeping its first ``k`` fixed-interface modes (from its family).

    ``memo``: kept across the links of one structure, the truncated family of equal links
    (one family, the same ``k``) is made once; keyed by the family's identity, so it must
    not outlive the structure.
    """
    if b.reduction is None or b.local_K is None or b.local_M is None:
        return b
    red = b.reduction
    key = (id(red), k)
    hit = None if memo is None else memo.get(key)
    if hit is None or hit[0] is not b.local_K or hit[1] is not b.local_M:
        d = n_boundary(b) + k
        hit = (b.local_K, b.local_M, b.local_K[:d, :d], b.local_M[:d, :d], evolve(
            red, omega2=red.omega2[:k], C=red.C[:k],
            cut=float(red.omega2[k]) if k < red.omega2.size else red.cut,
            V=None, Q=None))  # modes only (every mode of a partial family: its own cut)
        if memo is not None:
            memo[key] = hit
    rec = None
    if b.recovery is not None:
        rec = (b.recovery[0], b.recovery[1][:, : n_boundary(b) + k])
    return evolve(b, local_K=hit[2], local_M=hit[3], n_internal=k, recovery=rec,
                  reduction=hit[4])


def residual_directions(b: Beam, k: int) -> int:
    """Residual vectors a link could carry with ``k`` modes kept (0: none).

    A family with its whole fixed-interface spectrum gives the residual vectors from it; a
    finely meshed link's (:data:`FAMILY_MAX` modes) from its ``tail`` and ``static`` data
    (:class:`~pinflex.core.structure.SpectrumTail`), with fewer modes kept than it has. At
    most one vector per boundary DOF, and no more than the modes left out.
    """
    red = b.reduction
    if red is None or b.local_K is None:
        return 0
    if red.static is not None:  # partial spectrum: the interior's size bounds the modes
        if k >= red.omega2.size:
            return 0
        return max(0, min(n_boundary(b), red.static.shape[0] - n_boundary(b) - k))
    if math.isfinite(red.cut):
        return 0
    return max(0, min(n_boundary(b), red.omega2.size - k))


@dataclass(frozen=True, eq=False)
class ResidualModel:
    """A link family kept to ``k`` fixed-interface modes and ``r`` residual vectors.

    Pose-independent (the link's own axes): made once (:func:`residual_model`), placed at
    every pose by :func:`with_residual`.

    Attributes:
        family_K: the family's stiffness it was made from (compared by identity, as
            :func:`truncate`'s memo does: :func:`with_residual` makes the model again for
            another object of the family).
        k: fixed-interface modes kept.
        K: (nb + k + r, nb + k + r) stiffness: boundary, modes, residual vectors.
        M: the same mass.
        reduction: the error-bound data, with ``V`` and ``Q``.
        recovery: (6 f, nb + k + r) the full mesh's displacements of the coordinates, or
            None (the family has none).
    """

    family_K: FloatArray
    k: int
    K: FloatArray
    M: FloatArray
    reduction: LinkReduction
    recovery: FloatArray | None


def residual_model(b: Beam, k: int, r: int) -> ResidualModel | None:
    """The family of ``b`` with its first ``k`` fixed-interface modes and ``r`` residual vectors.

    The residual vectors are the interior's static response to the inertia that the kept
    modes leave, ``X = F_r B`` with ``B = M_ii Psi + M_ib`` and the residual flexibility
    ``F_r = K_ii^-1 - Phi_k Lambda_k^-1 Phi_k^T``: in the fixed-interface modal basis, the
    modes not kept ``j`` scaled by ``c_j / omega_j^2`` (``c_j`` the row of ``C``). They are
    K- and M-orthogonal to the kept modes, and ``X^T K_ii X`` is the error bound's ``E``: of
    its ``r`` directions of largest energy (``U``), ``V = U W`` with ``W^T U^T E1 U W = I``
    and ``W^T U^T E U W`` diagonal, so the stiffness keeps a diagonal interior block
    (:func:`pinflex.core.solvers.modal._modal_block`) and the mass coupling to the boundary
    is ``E V``. A Galerkin projection of the link as the family's: its frequencies are upper
    bounds, and :func:`pinflex.core.autoreduce.error_estimates` bounds them (the residual
    lives in the modes not kept). Measured (benchmarks/study_residual_modes.py): the 6-UPS
    with 6 modes and 6 vectors per leg link within 3.8e-9 of its full mesh, 6 modes alone
    2.2e-5.

    Args:
        b: a reduced link carrying its whole family (:func:`residual_directions` > 0).
        k: fixed-interface modes kept.
        r: residual vectors wanted (fewer if the family has fewer directions).

    Returns:
        The model, or None if the link has no residual vector to keep.
    """
    r = min(r, residual_directions(b, k))
    if r <= 0:
        return None
    red = cast(LinkReduction, b.reduction)
    Kf, Mf = cast(FloatArray, b.local_K), cast(FloatArray, b.local_M)
    nb = n_boundary(b)
    d = nb + k
    E, E1, E2 = tail_forms(red, k)
    lam, U = residual_basis(E)
    live = int(np.count_nonzero(lam > 1e-12 * max(float(lam[0]), 1e-300)))
    r = whole_directions(lam, min(r, live))
    while r > live:  # a repeated direction across the negligible ones: left out whole
        r = max((j for j in range(live) if whole_directions(lam, j) == j), default=0)
    if r <= 0:
        return None
    U = U[:, :r]
    mu, W = sla.eigh(symmetric_part(U.T @ E @ U), symmetric_part(U.T @ E1 @ U))
    V = U @ W
    Kr = np.zeros((d + r, d + r))
    Mr = np.zeros((d + r, d + r))
    Kr[:d, :d] = Kf[:d, :d]
    Kr[np.arange(d, d + r), np.arange(d, d + r)] = mu
    Mr[:d, :d] = Mf[:d, :d]
    Mr[:nb, d:] = E @ V
    Mr[d:, :nb] = Mr[:nb, d:].T
    Mr[np.arange(d, d + r), np.arange(d, d + r)] = 1.0
    rec = None
    if b.recovery is not None:
        T = b.recovery[1]
        rec = np.hstack([T[:, :d], residual_shapes(red, T, k) @ V])
    Q = np.block([[E, -E1], [-E1, E2]])  # the bound's form over [d; theta a]
    for arr in (Kr, Mr, V, Q, *(() if rec is None else (rec,))):
        arr.flags.writeable = False
    return ResidualModel(Kf, k, Kr, Mr, evolve(red, omega2=red.omega2[:k], C=red.C[:k],
                                               cut=float(red.omega2[k]), V=V, Q=Q), rec)


def tail_forms(red: LinkReduction, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The three forms of a family's residual vectors with ``k`` modes kept.

    ``E``, ``E1``, ``E2`` (nb, nb): ``sum c_j^T c_j / omega_j^(2, 4, 6)`` over the modes left
    out (``E = X^T K X``, ``E1 = X^T M X`` for the vectors ``X``). Summed over the tail of a
    whole spectrum; for a family with only its first modes, the products of its vectors
    ``X = S - Phi_k a`` (``a = C_k / omega_k^2``, ``S = K_ii^-1 B``) expanded on the
    :class:`~pinflex.core.structure.SpectrumTail`: ``E = X^T (B - M Phi_k C_k)``,
    ``E1 = X^T M X``, ``E2 = X^T M (S2 - Phi_k C_k / omega_k^4)``.
    """
    t = red.tail
    if t is not None:
        c, w = red.C[:k], red.omega2[:k]
        a, a2 = c / w[:, None], c / (w * w)[:, None]
        P1, P2, P3 = t.P1[:k], t.P2[:k, :k], t.P3[:k]
        return (symmetric_part(red.G - P1.T @ c - a.T @ c + a.T @ (P2 @ c)),
                symmetric_part(t.H1 - P1.T @ a - a.T @ P1 + a.T @ (P2 @ a)),
                symmetric_part(t.H2 - P1.T @ a2 - a.T @ P3 + a.T @ (P2 @ a2)))
    c, w = red.C[k:], red.omega2[k:]
    X = c / w[:, None]
    return (symmetric_part(c.T @ X), symmetric_part(X.T @ X),
            symmetric_part(X.T @ (X / w[:, None])))


def residual_shapes(red: LinkReduction, T: FloatArray, k: int) -> FloatArray:
    """(n, nb) the residual vectors ``X = F_r B`` of a family keeping ``k`` modes, on its mesh.

    ``T``: the family's recovery matrix (boundary columns, then its modes' shapes). From a
    whole spectrum, each mode left out ``j`` scaled by ``c_j / omega_j^2``; for a partial
    family, ``K_ii^-1 B`` (``static``) less the kept modes so scaled.
    """
    nb = red.C.shape[1]
    if red.static is not None:
        return red.static - T[:, nb : nb + k] @ (red.C[:k] / red.omega2[:k, None])
    return T[:, nb + k :] @ (red.C[k:] / red.omega2[k:, None])


def residual_basis(E: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``E``'s eigenvalues and vectors, largest first: the residual vectors' directions."""
    lam, U = np.linalg.eigh(E)
    return lam[::-1], U[:, ::-1]


def whole_directions(lam: FloatArray, r: int) -> int:
    """The fewest residual directions ``>= r`` that do not split a repeated ``E`` eigenvalue.

    ``lam``: ``E``'s eigenvalues, descending. A round tube's residual energy comes in pairs
    (bending in two planes), whose basis the eigensolver picks by round-off: as
    :func:`whole_clusters` for modes, a pair is kept whole or not at all, so the model does
    not depend on the BLAS in use.
    """
    n = lam.size
    while 0 < r < n and lam[r - 1] - lam[r] <= CLUSTER_RTOL * abs(lam[r - 1]):
        r += 1
    return r


def with_residual(b: Beam, model: ResidualModel) -> Beam:
    """The reduced link ``b`` (its whole family, at its pose) as ``model`` keeps it.

    ``model`` is used if it was made from ``b``'s family arrays (identity); otherwise (the
    Robot's cache made the family again since, the same numbers) it is made again from
    ``b`` with the same modes and vectors.
    """
    if model.family_K is not b.local_K:
        again = residual_model(b, model.k, int(cast(FloatArray, model.reduction.V).shape[1]))
        if again is None:  # cannot be: the same family gave this model
            raise ModelError(f"link {b.name!r}: no residual vector to keep with {model.k} "
                             f"modes")
        model = again
    rec = None if b.recovery is None or model.recovery is None else (b.recovery[0],
                                                                     model.recovery)
    return evolve(b, local_K=model.K, local_M=model.M,
                  n_internal=model.K.shape[0] - n_boundary(b), recovery=rec,
                  reduction=model.reduction)


CLUSTER_RTOL = 1e-6
"""Fixed-interface eigenvalues closer than this (relative) are one repeated eigenvalue."""


def whole_clusters(omega2: FloatArray, k: int) -> int:
    """The fewest modes ``>= k`` that do not split a repeated fixed-interface eigenvalue.

    A round tube bends alike in two planes: its fixed-interface modes come in pairs whose
    basis the eigensolver picks by round-off, so keeping one of a pair would make the
    answer depend on the BLAS in use (seen: 1e-7 on the five-bar between two OpenBLAS
    kernels). A truncation keeps a repeated eigenvalue's modes all or none.

    Args:
        omega2: (kmax,) the family's fixed-interface eigenvalues, ascending.
        k: modes asked for.
    """
    n = omega2.size
    while 0 < k < n and omega2[k] - omega2[k - 1] <= CLUSTER_RTOL * abs(omega2[k]):
        k += 1
    return k


def family_size(b: Beam) -> int:
    """Fixed-interface modes available in a reduced link's family (0 if not reduced)."""
    return 0 if b.reduction is None else int(b.reduction.omega2.size)
