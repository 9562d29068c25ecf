"""The ``condensed`` formulation on finely meshed links: its loops stay closed.

Its strain-energy rows ``H_i^T K_i x = 0`` are eliminated together with the loop-closure
rows. Unscaled, they carry the link's stiffness (2.5e15 on the five-bar at 1000 elements
per link), and the elimination's round-off clearing, which compares every row with the
largest, took the closure rows for empty and dropped them. The model then had a
coordinate with no stiffness, refused as "indefinite" (the 6-UPS from 100 elements per
link, the five-bar from 800). The reference: the same formulation on a coarse mesh
(converged to 2e-7 and better; tests/test_invariants.py checks it against the exact
formulation), and its number of independent constraint equations.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import pinflex


@pytest.mark.parametrize(("name", "elements", "rtol"), [
    # measured: 6-UPS within 1.7e-7 of 20 elements (the discretisation); five-bar within
    # 1.4e-5 of 20, the round-off of a 24000-DOF full mesh (the exact formulation's too)
    ("stewart", 100, 1e-6),
    ("fivebar", 1000, 5e-5),
])
def test_fine_condensed_mesh_keeps_its_closures(name: str, elements: int, rtol: float) -> None:
    robot = pinflex.load(name)
    coarse = pinflex.modes(robot, n=6, formulation="condensed", reduce=False, elements=20)
    fine = pinflex.modes(robot, n=6, formulation="condensed", reduce=False,
                         elements=elements)
    assert fine.assembly.closure_rank == coarse.assembly.closure_rank  # 30 (6-UPS) and 9
    np.testing.assert_allclose(fine.frequencies_hz, coarse.frequencies_hz, rtol=rtol)


def test_condensed_rows_are_not_a_map_of_the_whole_model() -> None:
    """Each condensed joint's rows were a link's (DOFs, n_z) map times its stiffness rows:
    1.1 GB per link at 1000 elements (measured with tracemalloc before: 2.3 GB peak; after:
    41 MB). The bound leaves room for the rest of the full mesh."""
    robot = pinflex.load("fivebar")
    pinflex.modes(robot, n=6, formulation="condensed", reduce=False, elements=100)  # warm
    tracemalloc.start()
    try:
        pinflex.modes(robot, n=6, formulation="condensed", reduce=False, elements=1000)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 300e6, f"{peak / 1e6:.0f} MB"
