"""The one rank policy (pinflex.core.rank): one tolerance, scale-aware, fragile decisions logged."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from pinflex.core.elimination import eliminate, null_space
from pinflex.core.rank import RANK_TOL, motion_scale, rank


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
