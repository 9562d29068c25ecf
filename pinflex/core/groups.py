"""Poses alike: which of many poses share a pattern, so that their work is done together."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["equal_rows"]


def equal_rows(rows: NDArray[np.generic]) -> list[NDArray[np.intp]]:
    """The indices of the equal rows of ``rows`` (P, k), grouped.

    Groups in order of first appearance, indices ascending within each: a batch's poses
    keep their order.
    """
    groups: dict[bytes, list[int]] = {}
    for p, r in enumerate(rows):
        groups.setdefault(r.tobytes(), []).append(p)
    return [np.array(g, dtype=np.intp) for g in groups.values()]
