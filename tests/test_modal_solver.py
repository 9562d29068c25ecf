"""The modal solver's edge cases (issue 9): an indefinite stiffness is refused, the sparse
path projects out the known mechanisms like the dense one, and a mass-less mechanism is
handled the same way on both paths. Closed forms: diagonal K and M, eigenvalues K_ii/M_ii.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
import scipy.sparse as sp

from pinflex.core.solvers.modal import solve
from pinflex.errors import AnalysisError


def _diag(k: list[float], m: list[float]) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    return sp.diags(np.array(k, dtype=float)).tocsr(), sp.diags(np.array(m, dtype=float)).tocsr()


@pytest.mark.parametrize("dense_max", [10_000, 0])  # dense path, sparse path
def test_indefinite_stiffness_is_an_error(dense_max: int) -> None:
    """omega^2 = -1e-3 < 0 was reported as 0 Hz with no word (clipped)."""
    K, M = _diag([-1e-3] + list(range(2, 40)), [1.0] * 39)
    with pytest.raises(AnalysisError, match="indefinite"):
        solve(K, M, 4, dense_max=dense_max)


def test_sparse_path_projects_mechanisms_out() -> None:
    """A mechanism given with the lowest computed pair not zero: the old sparse path
    dropped the lowest pair by position (here the negative one) with only a warning."""
    K, M = _diag([0.0, -1e-3] + list(range(2, 40)), [1.0] * 40)
    mech = np.zeros((40, 1))
    mech[0, 0] = 1.0
    with pytest.raises(AnalysisError, match="indefinite"):
        solve(K, M, 4, mechanisms=mech, dense_max=0)
    # and on a sound model both paths agree with the closed form
    K, M = _diag([0.0] + [float(i * i) for i in range(1, 40)], [2.0] * 40)
    for dm in (10_000, 0):
        e = solve(K, M, 5, mechanisms=mech, dense_max=dm)
        np.testing.assert_allclose(e.omega2, [i * i / 2.0 for i in range(1, 6)], rtol=1e-10)
        assert e.n_mechanisms == 1


def test_massless_mechanism_same_on_both_paths(caplog: pytest.LogCaptureFixture) -> None:
    """A motion with no stiffness and no mass: removed on both paths (was refused on the
    sparse path only)."""
    K, M = _diag([0.0, 0.0] + [float(i) for i in range(1, 40)], [0.0, 3.0] + [1.0] * 39)
    mech = np.zeros((41, 2))
    mech[0, 0] = mech[1, 1] = 1.0
    dense = solve(K, M, 4, mechanisms=mech, dense_max=10_000)
    with caplog.at_level(logging.WARNING, logger="pinflex.core.solvers.modal"):
        sparse = solve(K, M, 4, mechanisms=mech, dense_max=0)
    np.testing.assert_allclose(dense.omega2, [1.0, 2.0, 3.0, 4.0], rtol=1e-10)
    np.testing.assert_allclose(sparse.omega2, dense.omega2, rtol=1e-10)
    assert "mass-less" in caplog.text


def test_modal_block_path_is_the_general_one() -> None:
    """A stiffness with a diagonal block (a Craig-Bampton link's modal coordinates, here
    interleaved with the boundary rows) is solved from its boundary block alone: the same
    pairs as the general path (scipy.linalg.eigh) to rounding."""
    import scipy.linalg as sla

    from pinflex.core.solvers import modal

    rng = np.random.default_rng(3)
    nb, ni = 30, 20
    A = rng.standard_normal((nb, nb))
    Kbb = A @ A.T + nb * np.eye(nb)
    B = rng.standard_normal((nb + ni, nb + ni))
    M = B @ B.T + (nb + ni) * np.eye(nb + ni)
    K = np.zeros((nb + ni, nb + ni))
    K[:nb, :nb] = Kbb
    K[nb:, nb:] = np.diag(rng.uniform(50.0, 500.0, ni))
    p = rng.permutation(nb + ni)
    K, M = K[np.ix_(p, p)], M[np.ix_(p, p)]
    assert modal._modal_block(K, M, 6, modal._lapack(K, M)) is not None  # the path is taken
    eig = solve(K, M, 6)
    w = sla.eigh(K, M, subset_by_index=[0, 5], eigvals_only=True)
    np.testing.assert_allclose(eig.omega2, w, rtol=1e-12)
    np.testing.assert_allclose(K @ eig.shapes, M @ eig.shapes * eig.omega2, atol=1e-9)
    np.testing.assert_allclose(eig.shapes.T @ M @ eig.shapes, np.eye(6), atol=1e-12)


@pytest.mark.parametrize("case", ["dense", "splits", "repeated", "blocked"])
def test_largest_pairs_are_syevr_s(case: str, caplog: pytest.LogCaptureFixture) -> None:
    """The k largest pairs of a standard form (sytrd, sterf, stein, ormqr; syevr where the
    tridiagonal splits) are LAPACK syevr's to rounding: eigenvalues within 1e-13
    (relative to the largest), orthonormal vectors of residual below 1e-12, on a
    matrix of distinct eigenvalues, one of two uncoupled blocks (the tridiagonal splits),
    one with a double eigenvalue among the wanted (whether its tridiagonal form splits is
    a matter of rounding: here it does not, and stein keeps the pair orthogonal), and one
    past the blocked reduction's size
    (:data:`pinflex.core.solvers.modal.SYTRD_BLOCKED_MIN`)."""
    import scipy.linalg as sla

    from pinflex.core.solvers import modal

    rng = np.random.default_rng(7)
    N, k = (130, 10) if case == "blocked" else (40, 6)
    if case == "repeated":
        Q, _ = np.linalg.qr(rng.standard_normal((N, N)))
        mu = np.sort(rng.uniform(0.0, 1.0, N))
        mu[-2] = mu[-3]  # a double eigenvalue among the six largest
        C = (Q * mu) @ Q.T
        C = 0.5 * (C + C.T)
    else:
        A = rng.standard_normal((N, N))
        C = A @ A.T / N
        if case == "splits":
            C[: N // 2, N // 2 :] = C[N // 2 :, : N // 2] = 0.0
    with caplog.at_level(logging.DEBUG, logger="pinflex.core.solvers.modal"):
        w, Y = modal._largest(np.tril(C), k, modal._lapack(C, C))
    if case != "repeated":  # a double eigenvalue may or may not split T in rounding
        assert ("syevr" in caplog.text) == (case == "splits")  # the path taken
    w_ref = sla.eigh(C, subset_by_index=[N - k, N - 1], eigvals_only=True)
    np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-13 * w_ref[-1])
    np.testing.assert_allclose(Y.T @ Y, np.eye(k), atol=1e-12)
    assert np.abs(C @ Y - Y * w).max() <= 1e-12 * w_ref[-1]


def test_block_scaling_is_whole_matrix_scaling_bit_for_bit() -> None:
    """The pipeline's solve (exactly symmetric input, no mechanism) scales only the blocks
    the reduced links' structure uses; the checked path scales both whole matrices first.
    Each entry is multiplied by the same scale product, so the two give the same bits
    (pinflex.core.solvers.modal.solve)."""
    rng = np.random.default_rng(5)
    nb, ni = 24, 16
    A = rng.standard_normal((nb, nb))
    B = rng.standard_normal((nb + ni, nb + ni))
    K = np.zeros((nb + ni, nb + ni))
    K[:nb, :nb] = A @ A.T + nb * np.eye(nb)
    K[nb:, nb:] = np.diag(rng.uniform(50.0, 500.0, ni))
    M = B @ B.T + (nb + ni) * np.eye(nb + ni)
    s = np.exp(rng.uniform(-6.0, 6.0, nb + ni))  # tonnes next to grams: scaling matters
    K, M = K * np.multiply.outer(s, s), M * np.multiply.outer(s, s)
    p = rng.permutation(nb + ni)
    K, M = K[np.ix_(p, p)], M[np.ix_(p, p)]
    from pinflex.core.solvers import modal

    assert modal._modal_block(K, M, 5, modal._lapack(K, M), modal._scaling(K, M)) is not None
    fast = solve(K, M, 5, check_symmetric=False)
    checked = solve(K, M, 5, check_symmetric=True)  # symmetric: the same matrices, scaled whole
    assert np.array_equal(fast.omega2, checked.omega2)
    assert np.array_equal(fast.shapes, checked.shapes)


def test_sturm_count_of_a_diagonal_pencil() -> None:
    """The eigenvalues of diag(k) / diag(m) are k_i / m_i (closed form): the count below a
    shift is how many of them lie below it; at an eigenvalue it cannot be read."""
    from pinflex.core.solvers.sturm import count_below

    K, M = _diag([4.0, 1.0, 9.0, 16.0, 2.5], [1.0, 1.0, 1.0, 2.0, 0.5])  # 4, 1, 9, 8, 5
    assert [count_below(K, M, s) for s in (0.5, 1.5, 4.5, 6.0, 8.5, 10.0)] == [0, 1, 2, 3, 4, 5]
    assert count_below(K, M, 9.0) is None  # K - 9 M is singular


def test_sturm_check_solves_again_where_a_pair_was_missed(
        caplog: pytest.LogCaptureFixture) -> None:
    """A solver that leaves out the third eigenvalue (as eigsh can, of a close pair) is
    asked again for more pairs and its answer taken the second time; one that always
    leaves it out is an error naming the count. Closed form: diagonal K, M = I."""
    from pinflex.core.solvers.sturm import lowest_checked

    k = np.arange(1.0, 41.0)
    K, M = _diag(list(k), [1.0] * 40)
    calls: list[tuple[int, int]] = []

    def solver(drops: set[int]) -> object:
        def lowest(pairs: int, attempt: int) -> tuple[np.ndarray, np.ndarray]:
            calls.append((pairs, attempt))
            keep = [i for i in range(40) if not (attempt in drops and i == 2)][:pairs]
            return k[keep], np.eye(40)[:, keep]
        return lowest

    with caplog.at_level(logging.INFO, logger="pinflex.core.solvers.sturm"):
        w, V = lowest_checked(solver({0}), K, M, 5, "test")
    np.testing.assert_array_equal(w, [1.0, 2.0, 3.0, 4.0, 5.0])
    assert V.shape == (40, 5) and calls == [(5, 0), (8, 1)]
    assert "missed 1 eigenvalue(s)" in caplog.text
    with pytest.raises(AnalysisError, match="misses 1 eigenvalue"):
        lowest_checked(solver({0, 1, 2}), K, M, 5, "test")


def test_sparse_full_mesh_keeps_both_modes_of_a_close_pair() -> None:
    """The 2-PRRR meshed with 20 elements per link, full mesh (480 DOFs: the sparse path),
    at a pose where its two legs' modes 134.673 and 134.817 Hz are close: eigsh's subspace
    gave 134.817 Hz as the 4th mode and no 134.673 Hz at all (1.1e-3 off, the map's bound
    check found it, 2026-12-25). Reference: LAPACK's dense eigh of the same assembled
    matrices (its 3 zero-stiffness motions first), unscaled, whose own rounding on this
    mesh is 7e-8 on mode 1: compared within 1e-6 (the pair is 1.1e-3 apart)."""
    import scipy.linalg as sla

    import pinflex
    from pinflex.core.storage import dense

    robot = pinflex.load("2prrr")
    res = pinflex.modes(robot, {"mot1": 1 / 30, "mot2": -0.1}, n=4, elements=20, reduce=False)
    a = res.assembly
    assert sp.issparse(a.K) and a.mechanisms.shape[1] == 3
    w = sla.eigh(dense(a.K), dense(a.M), eigvals_only=True, subset_by_index=[3, 7])
    ref = np.sqrt(w) / (2 * np.pi)
    np.testing.assert_allclose(res.frequencies_hz, ref[:4], rtol=1e-6)
    assert res.frequencies_hz[3] == pytest.approx(134.6730, abs=1e-3)
