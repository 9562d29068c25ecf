"""Finely meshed links keep sparse matrices: the same numbers as dense ones.

A link of more than ``DENSE_MAX`` DOFs (66 elements and more) is assembled from its
elements' COO triplets into CSR matrices, rotated by sparse products and assembled by its
nonzeros; below, dense as before. Reference: the same matrices made dense, through the
dense code (assemble_chain, rotate_block, the raw assembly of dense link matrices), which
the rest of the suite checks against closed forms and OpenSeesPy. Tolerances: round-off of
the summation order (1e-13 of the largest entry; on frequencies, that round-off through
the model's conditioning, as measured in the last test).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

import pinflex
from pinflex.core.assembly import assemble
from pinflex.core.assembly.links import rotate_block, straight_link_matrices
from pinflex.core.elements import beam as beam_elements
from pinflex.core.sections import Material, tube
from pinflex.core.solvers.modal import solve
from pinflex.core.storage import DENSE_MAX


def _elements(n: int) -> np.ndarray:
    L = np.linspace(0.01, 0.02, n)  # unequal lengths: every element's matrix differs
    one = np.ones(n)
    props = beam_elements.ElementProps(L, 1e-4 * one, 2e-9 * one, 3e-9 * one, 4e-9 * one,
                                       7e10 * one, 2.6e10 * one, 2700.0 * one, 0.85 * one,
                                       0.85 * one)
    return beam_elements.local_stiffness(props, "timoshenko")


def test_chain_assembled_sparse_is_the_dense_chain() -> None:
    el = _elements(80)
    dense = beam_elements.assemble_chain(el)
    sparse = beam_elements.assemble_chain(el, sparse=True)
    assert sp.issparse(sparse) and sparse.shape == dense.shape
    assert np.abs(sparse.toarray() - dense).max() <= 1e-13 * np.abs(dense).max()
    assert sparse.nnz < 0.05 * dense.size  # its band only


def test_links_above_the_threshold_are_sparse() -> None:
    sec = tube(0.02, 0.018)
    mat = Material(E=7e10, G=2.6e10, rho=2700.0)
    small = straight_link_matrices((0.01,) * 60, sec, mat, "euler", False)  # 366 DOFs
    big = straight_link_matrices((0.01,) * 70, sec, mat, "euler", False)  # 426 DOFs
    assert 6 * 61 <= DENSE_MAX < 6 * 71
    assert not any(sp.issparse(A) for A in small)
    assert all(sp.issparse(A) and not A.data.flags.writeable for A in big)  # shared: read-only


def test_sparse_rotation_is_the_dense_rotation() -> None:
    A = beam_elements.assemble_chain(_elements(70), sparse=True)
    c, s = np.cos(0.7), np.sin(0.7)
    R = np.array([[c, s, 0.0], [-s * 0.6, c * 0.6, 0.8], [s * 0.8, -c * 0.8, 0.6]])
    got = rotate_block(A, R, 71)
    want = rotate_block(A.toarray(), R, 71)
    assert sp.issparse(got)
    assert np.abs(got.toarray() - want).max() <= 1e-13 * np.abs(want).max()


def test_full_mesh_of_sparse_links_is_the_dense_assembly() -> None:
    """The five-bar with 100 elements per link (606 DOFs each), on its full mesh: the
    frequencies from its sparse link matrices are those of the same structure with the
    link matrices made dense, within 1e-8 (measured: up to 1.1e-9, the summation order's
    round-off through a 2397-DOF model whose full mesh is itself within 1.9e-8 of the
    converged answer)."""
    robot = pinflex.load("fivebar")
    full = pinflex.modes(robot, n=6, elements=100, reduce=False)
    s = full.assembly.structure
    assert all(sp.issparse(full.assembly.beam_mats[b.name].K) for b in s.beams)
    dense = replace(s, beams=tuple(replace(b, local_K=b.local_K.toarray(),
                                           local_M=b.local_M.toarray()) for b in s.beams))
    a = assemble(dense)
    ref = solve(a.K, a.M, 6, a.mechanisms)
    f = np.sqrt(ref.omega2) / (2 * np.pi)
    assert np.allclose(full.frequencies_hz, f, rtol=1e-8, atol=0.0)


@pytest.mark.parametrize("elements", [66, 67, 68])
def test_links_just_above_the_threshold(elements: int) -> None:
    """66 and 67 elements: sparse link matrices (402 and 408 DOFs) whose interior (390,
    396) is reduced by the dense family; 68: the sparse family. Each reduced model within
    its stated bound of its full mesh (the reference: reduce=False)."""
    robot = pinflex.load("fivebar")
    auto = pinflex.modes(robot, n=6, elements=elements)
    full = pinflex.modes(robot, n=6, elements=elements, reduce=False)
    assert all(sp.issparse(full.assembly.beam_mats[b.name].K)
               for b in full.assembly.structure.beams)
    rel = np.abs(auto.frequencies_hz / full.frequencies_hz - 1.0)
    assert np.all(rel <= auto.error_estimate), (rel, auto.error_estimate)
