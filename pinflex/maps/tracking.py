"""Mode following across a grid of poses by the Modal Assurance Criterion (MAC).

Frequencies sorted at each pose swap places where two modes cross; following each mode by
its shape keeps "the first bending mode of the left leg" one curve. The poses of a grid are
visited in C order (last axis fastest). Each new pose is matched to the poses just before
it along every axis (index - 1 on one axis) that were analysed; if there are none, to the
last analysed pose. The MAC matrices against those neighbours (in their tracked order) are
averaged and the assignment of modes to tracks maximising the total MAC is taken
(Hungarian algorithm, :func:`scipy.optimize.linear_sum_assignment`).

MAC(a, b) = (a . b)^2 / ((a . a)(b . b)), on the raw displacement vectors of
:meth:`pinflex.results.ModalResult.raw`, whose layout is the same at every pose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def mac_matrix(a: FloatArray, b: FloatArray) -> FloatArray:
    """MAC between the columns of two mode-shape matrices.

    Args:
        a: (m, na) shapes.
        b: (m, nb) shapes.

    Returns:
        (na, nb) MAC values in [0, 1]; 0 where a shape is zero.

    """
    num = (a.T @ b) ** 2
    den = np.outer(np.einsum("ij,ij->j", a, a), np.einsum("ij,ij->j", b, b))
    with np.errstate(invalid="ignore", divide="ignore"):
        m = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.asarray(m, dtype=float)


@dataclass(frozen=True)
class Match:
    """The tracking of one pose.

    Attributes:
        order: (n,) ``order[k]`` is the index (0-based, in ascending frequency) of the mode
            that continues track k; ``frequencies[order]`` are the tracked frequencies.
        mac_min: smallest MAC of the assignment (1 = every mode found unchanged; low values
            flag an uncertain match); NaN at a pose with nothing to compare to.

    """

    order: IntArray
    mac_min: float


class ModeTracker:
    """Follows modes over a grid visited in C order (see the module docstring).

    Args:
        shape: the grid shape.
        n: number of modes per pose.

    """

    def __init__(self, shape: Sequence[int], n: int) -> None:
        self.shape = tuple(int(s) for s in shape)
        self.n = int(n)
        strides = np.cumprod((1,) + self.shape[:0:-1])[::-1]
        self._strides = tuple(int(s) for s in strides)
        self._keep = max(self._strides) if self._strides else 1
        self._buf: dict[int, FloatArray] = {}
        self._last: int | None = None

    def update(self, flat: int, shapes: FloatArray) -> Match:
        """Match the modes of the pose with flat (C-order) index ``flat``.

        Args:
            flat: flat index of the pose; calls come in increasing ``flat``.
            shapes: (m, n) raw shapes of the pose, columns in ascending frequency.

        Returns:
            The :class:`Match`.

        """
        idx = np.unravel_index(flat, self.shape)
        refs = [self._buf[flat - s] for a, s in enumerate(self._strides)
                if idx[a] > 0 and (flat - s) in self._buf]
        if not refs and self._last is not None and self._last in self._buf:
            refs = [self._buf[self._last]]
        k = shapes.shape[1]
        if not refs:
            order = np.arange(k)
            mac_min = float("nan")
        else:
            M = np.mean([mac_matrix(r, shapes) for r in refs], axis=0)
            rows, cols = linear_sum_assignment(M, maximize=True)
            order = cols[np.argsort(rows)]
            mac_min = float(np.min(M[np.arange(k), order]))
        self._buf[flat] = np.ascontiguousarray(shapes[:, order])
        self._last = flat
        for key in [key for key in self._buf if key < flat - self._keep]:
            del self._buf[key]
        return Match(order.astype(np.int64), mac_min)

    def state(self) -> dict[str, NDArray[np.generic]]:
        """Return the tracker's memory as arrays (to save next to a map file and resume)."""
        keys = sorted(self._buf)
        shapes = (np.stack([self._buf[k] for k in keys]) if keys
                  else np.zeros((0, 0, self.n)))
        return {"track_index": np.array(keys, dtype=np.int64), "track_shapes": shapes,
                "track_last": np.array(-1 if self._last is None else self._last)}

    def restore(self, state: dict[str, NDArray[np.generic]]) -> None:
        """Reload a memory saved by :meth:`state`."""
        keys = np.asarray(state["track_index"], dtype=np.int64)
        shapes = np.asarray(state["track_shapes"], dtype=float)
        self._buf = {int(k): shapes[i] for i, k in enumerate(keys)}
        last = int(np.asarray(state["track_last"]))
        self._last = None if last < 0 else last
