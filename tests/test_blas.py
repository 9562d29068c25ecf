"""``one_blas_thread``: one BLAS thread inside, the previous count restored after."""

from __future__ import annotations

import numpy as np
import scipy.linalg  # noqa: F401 - loads scipy's BLAS, as the analysis does
from threadpoolctl import ThreadpoolController

from pinflex._blas import one_blas_thread


def _counts() -> list[int]:
    return [c.get_num_threads()
            for c in ThreadpoolController().select(user_api="blas").lib_controllers]


def test_one_thread_inside_and_restored_after() -> None:
    np.ones((2, 2)) @ np.ones((2, 2))
    before = _counts()
    with one_blas_thread():
        assert all(n == 1 for n in _counts())
        with one_blas_thread():  # nested: still one, and the outer restore is the one
            assert all(n == 1 for n in _counts())
        assert all(n == 1 for n in _counts())
    assert _counts() == before


def test_disabled_changes_nothing() -> None:
    before = _counts()
    with one_blas_thread(enabled=False):
        assert _counts() == before
