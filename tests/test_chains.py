"""A meshed link's static condensation keeps its digits on a fine mesh.

References: a uniform straight beam condensed onto its ends is exactly the one element of
its whole length (Euler and Timoshenko elements are exact for end loads); on a coarse
mesh, the Schur complement ``K_bb - K_bi K_ii^-1 K_ib`` (no digits lost there). At the
robot level, the 3T1R's frequencies on a coarse mesh: its parallelogram bars' low
stiffness made the Galerkin product's rounding show (4.1e-4 on its first frequency at 400
elements per link, with a stated bound of 3.1e-5).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import pinflex
from pinflex.core.assembly.links import straight_link_matrices
from pinflex.core.chains import chain_condensation, chain_nodes
from pinflex.core.joints import rigid_offset
from pinflex.core.sections import Material, rectangle
from pinflex.core.solvers.roundoff import roundoff_estimates
from pinflex.core.storage import dense
from pinflex.errors import ModelError

MAT = Material(E=7e10, G=2.6e10, rho=2700.0)
BAR = rectangle(0.01, 0.055)  # the 3T1R's parallelogram bar


def _schur(K: np.ndarray, nodes: list[int]) -> np.ndarray:
    b = [6 * i + k for i in nodes for k in range(6)]
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    return K[np.ix_(b, b)] - K[np.ix_(b, i)] @ np.linalg.solve(K[np.ix_(i, i)], K[np.ix_(i, b)])


@pytest.mark.parametrize("theory", ["euler", "timoshenko"])
@pytest.mark.parametrize("n", [1, 4, 400, 1000])
def test_uniform_chain_condenses_to_its_one_element(theory: str, n: int) -> None:
    L = 0.4
    one = dense(straight_link_matrices((L,), BAR, MAT, theory, False)[0])
    K = straight_link_matrices((L / n,) * n, BAR, MAT, theory, False)[0]
    assert sp.issparse(K) == (n >= 66)
    got = chain_condensation(K, np.full(n, L / n), [0, n])
    d = np.sqrt(np.diag(one))
    # measured 1.5e-13 at 1000 elements; the Galerkin product Psi^T K Psi 1e-6 there
    assert np.abs(got - one).max() <= 1e-12 * d.max() ** 2
    assert (np.abs(got - one) / np.outer(d, d)).max() <= 1e-12


@pytest.mark.parametrize("nodes", [[0, 2, 4], [1, 3], [0, 1]])
def test_middle_nodes_and_overhangs_are_the_schur_complement(nodes: list[int]) -> None:
    lengths = (0.05, 0.1, 0.07, 0.18)  # unequal: each element differs
    K = dense(straight_link_matrices(lengths, BAR, MAT, "timoshenko", False)[0])
    ref = _schur(K, nodes)
    got = chain_condensation(K, np.array(lengths), nodes)
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max()  # measured 2e-16


def test_rigid_motions_are_its_null_space() -> None:
    n, L = 300, 0.4
    K = straight_link_matrices((L / n,) * n, BAR, MAT, "euler", False)[0]
    got = chain_condensation(K, np.full(n, L / n), [0, 150, n])
    R = np.vstack([rigid_offset(np.array([x, 0.0, 0.0])) for x in (0.0, 0.2, L)])
    assert np.abs(got @ R).max() <= 1e-12 * np.abs(got).max()


def test_chain_nodes_are_whole_nodes_in_order() -> None:
    assert chain_nodes(np.array([*range(6), *range(24, 30)])) == [0, 4]
    for bad in ([0, 1, 2, 3, 4, 5, 24], [*range(1, 7)], [*range(24, 30), *range(6)]):
        with pytest.raises(ModelError, match="whole nodes in increasing order"):
            chain_nodes(np.array(bad))


@pytest.mark.parametrize("reduce", ["auto", 2])
def test_finely_meshed_3t1r_keeps_its_frequencies(reduce: str | int) -> None:
    robot = pinflex.load("3t1r")
    coarse = pinflex.modes(robot, n=6, elements=20, reduce=reduce)
    fine = pinflex.modes(robot, n=6, elements=400, reduce=reduce)
    # measured: within 7.6e-10 (auto) and 8.6e-10 (reduce=2) of 20 elements; before, 4.1e-4
    np.testing.assert_allclose(fine.frequencies_hz, coarse.frequencies_hz, rtol=1e-7)
    assert np.all(np.abs(fine.frequencies_hz / coarse.frequencies_hz - 1)
                  <= fine.error_estimate + coarse.error_estimate)


def test_fine_full_mesh_says_its_round_off(caplog: pytest.LogCaptureFixture) -> None:
    """The full mesh has no such remedy (its nodes are its coordinates): a warning, with a
    first-order estimate that covers the 3T1R's measured errors."""
    robot = pinflex.load("3t1r")
    coarse = pinflex.modes(robot, n=6, elements=20, reduce=False)
    est = roundoff_estimates(coarse.assembly.K, coarse.assembly.M,
                             (2 * np.pi * coarse.frequencies_hz) ** 2, coarse.shapes)
    assert est.max() < 1e-6  # measured 5.0e-7
    with caplog.at_level("WARNING", logger="pinflex.analysis"):
        fine = pinflex.modes(robot, n=6, elements=200, reduce=False)
        pinflex.modes(robot, n=6, elements=200, reduce=False)  # said once per robot
    said = [r.getMessage() for r in caplog.records if "round-off" in r.getMessage()]
    assert len(said) == 1 and "may carry round-off of up to" in said[0], said
    est = roundoff_estimates(fine.assembly.K, fine.assembly.M,
                             (2 * np.pi * fine.frequencies_hz) ** 2, fine.shapes)
    err = np.abs(fine.frequencies_hz / coarse.frequencies_hz - 1)
    # measured: errors up to 3.3e-5, at most 0.28 of the estimate
    # (3.5e-3 on the first); the 20-element mesh is converged to 1e-7
    assert np.all(err <= est), (err, est)
