"""Mode following across a grid of poses by the Modal Assurance Criterion (MAC).

Frequencies sorted at each pose swap places where two modes cross; following each mode by
its shape keeps "the first bending mode of the left leg" one curve. The poses of a grid are
visited in C order (last axis fastest). Each new pose is matched to the poses just before
it along every axis (index - 1 on one axis) that were analysed; if there are none, to the
last analysed pose. The MAC matrices against those neighbours (in their tracked order) are
averaged and the assignment of modes to tracks maximising the total MAC is taken
(Hungarian algorithm, :func:`scipy.optimize.linear_sum_assignment`).

MAC(a, b) = (a . b)^2 / ((a . a)(b . b)), on the raw displacement vectors of
:meth:`pinflex.results.ModalResult.raw`, whose layout is the same at every pose. The tracker
keeps each pose's shapes scaled to unit length, so the MAC against a neighbour is one
product, ``(U^T u)^2`` (the same numbers as :func:`mac_matrix` to round-off).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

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


def _unit_columns(a: FloatArray) -> FloatArray:
    """(m, n) the columns of ``a`` scaled to unit length; a zero column stays zero."""
    norm = np.sqrt(np.einsum("ij,ij->j", a, a))
    return a / np.where(norm > 0.0, norm, 1.0)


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
        # per pose: its shapes as unit columns (ascending frequency) and its track order
        self._buf: dict[int, tuple[FloatArray, IntArray]] = {}
        self._last: int | None = None

    def update(self, flat: int, shapes: FloatArray) -> Match:
        """Match the modes of the pose with flat (C-order) index ``flat``.

        Args:
            flat: flat index of the pose; calls come in increasing ``flat``.
            shapes: (m, n) raw shapes of the pose, columns in ascending frequency.

        Returns:
            The :class:`Match`.

        """
        buf = self._buf
        refs = []
        rest = flat
        for s in self._strides:  # the neighbour one step back along each axis
            i, rest = divmod(rest, s)
            if i > 0 and flat - s in buf:
                refs.append(buf[flat - s])
        if not refs and self._last is not None and self._last in buf:
            refs = [buf[self._last]]
        k = shapes.shape[1]
        unit = _unit_columns(shapes)
        if not refs:
            order = np.arange(k)
            mac_min = float("nan")
        else:
            # MAC against a neighbour's tracks: its unit shapes' products, rows in track order
            u, o = refs[0]
            M = (u.T @ unit)[o] ** 2
            for u, o in refs[1:]:
                M += (u.T @ unit)[o] ** 2
            if len(refs) > 1:
                M /= len(refs)
            diag = np.diagonal(M)
            if k and (diag > np.where(np.eye(k, dtype=bool), -np.inf, M).max(axis=1)).all():
                # each track's largest MAC strictly on its own mode: the one assignment of
                # the largest total (any other loses in a row and gains in none)
                order = np.arange(k)
                mac_min = float(diag.min())
            else:
                # imported here: scipy.optimize takes 0.1-0.4 s to import, which every
                # ``import pinflex`` (a CLI call) paid when only maps use it
                from scipy.optimize import linear_sum_assignment

                rows, cols = linear_sum_assignment(M, maximize=True)
                order = cols[np.argsort(rows)]
                mac_min = float(M[rows, cols].min())
        buf[flat] = (unit, order)
        self._last = flat
        for key in [key for key in buf if key < flat - self._keep]:
            del buf[key]
        return Match(order.astype(np.int64), mac_min)

    def state(self) -> dict[str, NDArray[np.generic]]:
        """Return the tracker's memory as arrays (to save next to a map file and resume)."""
        keys = sorted(self._buf)
        shapes = (np.stack([u[:, o] for u, o in (self._buf[k] for k in keys)]) if keys
                  else np.zeros((0, 0, self.n)))
        return {"track_index": np.array(keys, dtype=np.int64), "track_shapes": shapes,
                "track_last": np.array(-1 if self._last is None else self._last)}

    def restore(self, state: dict[str, NDArray[np.generic]]) -> None:
        """Reload a memory saved by :meth:`state`."""
        keys = np.asarray(state["track_index"], dtype=np.int64)
        shapes = np.asarray(state["track_shapes"], dtype=float)
        # saved in track order, as unit columns (a memory saved before they were: scaled here)
        self._buf = {int(k): (_unit_columns(shapes[i]), np.arange(shapes.shape[2]))
                     for i, k in enumerate(keys)}
        last = int(np.asarray(state["track_last"]))
        self._last = None if last < 0 else last
