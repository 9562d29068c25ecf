"""The one rank policy (pinflex.core.rank): one tolerance, scale-aware, fragile decisions logged."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from pinflex.core.elimination import Elimination, eliminate, eliminate_many, null_space
from pinflex.core.rank import RANK_TOL, motion_scale, rank, ranks
from pinflex.errors import ModelError


def test_rank_counts_above_the_tolerance() -> None:
    assert rank(np.array([1.0, 0.5, 0.1 * RANK_TOL])) == 2
    assert rank(np.array([2.0, 3.0 * RANK_TOL]), reference=1.0) == 2
    assert rank(np.zeros(3)) == 0


def test_near_threshold_is_logged(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.DEBUG, logger="pinflex.core.rank"):
        rank(np.array([1.0, 3.0 * RANK_TOL]), what="closure elimination")
    assert "closure elimination" in caplog.text and "fragile" in caplog.text


def test_metres_and_radians_compare() -> None:
    """A rotation of 1e-8 rad on a 1 m robot is a 1e-8 m motion: below 1e-9 relative it is
    not, so one equation coupling a 1 m translation and that small rotation has full rank,
    and the elimination and the null space agree on it (same policy)."""
    C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1e-8]])
    scale = np.array([1.0, 1.0, 1.0]) * motion_scale(1.0)[3:]
    e = eliminate(C, scale)
    N = null_space(C, scale)
    assert e.rank == 2 and N.shape[1] == 1


def test_equal_columns_are_pivoted_in_z_order() -> None:
    """Columns of equal norm (a symmetric robot's) give the same split whatever the
    round-off: the first in z order is the slave (PIVOT_PREFERENCE), where plain pivoting
    takes the one larger by 1e-15. A column larger by more than the 1 % preference is
    still the pivot: the split is that of plain pivoting whenever the norms decide it."""
    scale = np.ones(3)
    for eps in (0.0, 1e-15, -1e-15):
        e = eliminate(np.array([[1.0, 1.0 + eps, 0.5]]), scale)
        np.testing.assert_array_equal(e.slaves, [0])
        np.testing.assert_allclose(e.X, [[-(1.0 + eps), -0.5]], rtol=1e-15)
    e = eliminate(np.array([[1.0, 1.05, 0.5]]), scale)
    np.testing.assert_array_equal(e.slaves, [1])


def test_slaves_are_in_z_order() -> None:
    """One split, one Elimination layout: slaves sorted, X's rows with them (z = T q)."""
    rng = np.random.default_rng(3)
    C = rng.standard_normal((4, 9))
    e = eliminate(C, np.ones(9))
    assert np.all(np.diff(e.slaves) > 0)
    q = rng.standard_normal(e.masters.size)
    z = np.zeros(9)
    z[e.masters], z[e.slaves] = q, e.X @ q
    np.testing.assert_allclose(C @ z, 0.0, atol=1e-12)


def test_null_space_of_square_systems() -> None:
    """As many equations as unknowns (the 6-UPS's mechanism test is 18 x 18): full rank
    gives no motion, from the singular values alone; a rank-deficient one its null space,
    the same policy (a row that is a combination of others, scaled rows)."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    scale = np.ones(5)
    assert null_space(A, scale).shape == (5, 0)
    B = A.copy()
    B[4] = B[0] + 2.0 * B[1]  # rank 4
    N = null_space(B, scale)
    assert N.shape == (5, 1)
    assert np.abs(B @ N).max() < 1e-12 * np.abs(B).max()
    # rows dependent only to within the rank tolerance count as dependent
    C = B.copy()
    C[4] += 0.1 * RANK_TOL * np.abs(C[4]).max() * rng.standard_normal(5)
    assert null_space(C, scale).shape == (5, 1)
    # and the eliminations agree: 4 independent closure equations of 5
    assert eliminate(B, scale).rank == 4


def test_equations_not_finite_are_refused() -> None:
    """A NaN in the closure equations (a NaN in the geometry) is an error, never a row
    silently dropped as empty by the scaling (which compares against a NaN maximum)."""
    C = np.array([[1.0, 0.0, -1.0], [0.0, np.nan, 0.0]])
    with pytest.raises(ModelError, match="not finite"):
        eliminate(C, np.ones(3))
    with pytest.raises(ModelError, match="not finite"):
        eliminate(np.full((1, 3), np.nan), np.ones(3))
    with pytest.raises(ModelError, match="mechanism rank test: the equations are not finite"):
        null_space(C, np.ones(3), what="mechanism rank test")


def _same(a: Elimination, b: Elimination) -> bool:
    """The two eliminations are the same, bit for bit."""
    return (a.n_z, a.rank, a.n_equations) == (b.n_z, b.rank, b.n_equations) \
        and np.array_equal(a.masters, b.masters) and np.array_equal(a.slaves, b.slaves) \
        and a.X.shape == b.X.shape and a.X.tobytes() == b.X.tobytes()


def test_eliminations_of_many_poses_are_each_poses_own() -> None:
    """eliminate_many gives eliminate's answer at every pose, bit for bit, whatever the
    company: poses of one split pivoted in different orders, other splits and ranks,
    other involved coordinates and kept rows, a pose whose equations are all empty."""
    rng = np.random.default_rng(11)
    n_p, m, n_z = 12, 5, 14
    base = rng.standard_normal((m, n_z)) * (rng.random((m, n_z)) < 0.5)
    C = np.repeat(base[None], n_p, axis=0) * (1.0 + 0.2 * rng.standard_normal((n_p, m, n_z)))
    C[3, 4] = C[3, 0] + 2.0 * C[3, 1]  # rank 4 there
    C[5, :, 2] = 0.0  # a coordinate not involved at this pose
    C[6, 2] = 0.0  # an empty row
    C[7] = 0.0  # no equation at all
    C[8] = C[1]  # a pose equal to another
    C[9, :, [0, 1]] = C[9, :, [1, 0]]  # the same split, pivoted in another order
    scale = 1.0 + rng.random((n_p, n_z))
    many = eliminate_many(C, scale)
    assert len(many) == n_p
    for k, e in enumerate(many):
        assert _same(e, eliminate(C[k], scale[k])), k
    assert many[3].rank == 4 and many[7].rank == 0
    assert len({e.slaves.tobytes() for e in many}) > 2


def test_eliminations_of_many_poses_refuse_what_one_refuses() -> None:
    """A NaN at one pose of many: the ModelError of eliminate, naming the elimination;
    no equations at all: the identity at every pose."""
    C = np.ones((3, 2, 4))
    C[1, 0, 2] = np.nan
    with pytest.raises(ModelError, match="closure elimination: the equations are not finite"):
        eliminate_many(C, np.ones((3, 4)))
    for e in eliminate_many(np.zeros((2, 0, 4)), np.ones((2, 4))):
        np.testing.assert_array_equal(e.masters, np.arange(4))
        assert e.rank == 0


def test_ranks_of_many_rows_are_rank_of_each(caplog: pytest.LogCaptureFixture) -> None:
    """rank.ranks: rank of each row, the same counts and the same fragile-decision log."""
    v = np.array([[1.0, 0.5, 0.01 * RANK_TOL], [0.0, 0.0, 0.0], [1.0, 3.0 * RANK_TOL, 0.0]])
    with caplog.at_level(logging.DEBUG, logger="pinflex.core.rank"):
        np.testing.assert_array_equal(ranks(v, what="closure elimination"), [2, 0, 2])
    assert [r.getMessage() for r in caplog.records] == [
        "closure elimination: value(s) 3e-09 within a decade of the rank threshold 1e-09: "
        "the rank decision is fragile (a near-singular pose)"]
    assert [rank(r) for r in v] == [2, 0, 2]
    assert ranks(np.zeros((2, 0))).tolist() == [0, 0]
