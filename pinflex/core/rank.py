"""The one rank policy of the core: when is a direction independent, when is it zero.

Three questions ask the same thing in different words: how many loop-closure equations
are independent (:mod:`pinflex.core.elimination`), how many strain-free motions the
rigid-link mechanism has (:mod:`pinflex.core.assembly.mechanisms`), and along which
directions a frame has no stiffness (:mod:`pinflex.core.solvers.statics`). They are all
answered here, by one function with one tolerance, on quantities made comparable first:
translations in metres and rotations in radians times a characteristic length of the
robot [m], so that a rotation of 1e-9 rad is not compared with a translation of 1 m.

Near a singular pose a value can fall close to the threshold; such a value is logged at
DEBUG level (it is where a rank decision is fragile).
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

RANK_TOL = 1e-9
"""Relative tolerance: a singular value below ``RANK_TOL * reference`` counts as zero."""


def rank(values: FloatArray, reference: float | None = None, what: str = "rank") -> int:
    """Numerical rank from singular values (or the diagonal of a pivoted QR's R).

    Args:
        values: (k,) magnitudes, largest first (singular values, or ``|diag(R)|`` of a
            column-pivoted QR), of a matrix whose columns and rows are scaled by
            :func:`scaled_rows` or :func:`motion_scale`.
        reference: the size a nonzero value is compared with (default: the largest).
        what: what is being ranked, for the DEBUG log line.

    Returns:
        The number of values above ``RANK_TOL * reference``.
    """
    v = np.abs(np.asarray(values, dtype=float))
    if v.size == 0:
        return 0
    ref = float(v.max()) if reference is None else float(reference)
    if not ref > 0.0:
        return 0
    thr = RANK_TOL * ref
    near = v[(v > 0.1 * thr) & (v < 10.0 * thr)]
    if near.size and log.isEnabledFor(logging.DEBUG):
        _log_fragile(what, near, thr)
    return int(np.count_nonzero(v > thr))


def ranks(values: FloatArray, what: str = "rank") -> NDArray[np.int64]:
    """:func:`rank` of each row of ``values`` (P, k): the same counts, and the same log lines.

    Args:
        values: (P, k) magnitudes, each row as :func:`rank`'s ``values``.
        what: what is being ranked, for the DEBUG log line.
    """
    v = np.abs(values)
    if v.shape[1] == 0:
        return np.zeros(v.shape[0], dtype=np.int64)
    thr = RANK_TOL * v.max(axis=1)  # a row of zeros: thr = 0, no value above it
    near = (v > 0.1 * thr[:, None]) & (v < 10.0 * thr[:, None])
    if near.any() and log.isEnabledFor(logging.DEBUG):
        for k in np.flatnonzero(near.any(axis=1)):
            _log_fragile(what, v[k, near[k]], float(thr[k]))
    return np.count_nonzero(v > thr[:, None], axis=1).astype(np.int64)


def _log_fragile(what: str, near: FloatArray, thr: float) -> None:
    """The DEBUG line of a rank decision with values ``near`` its threshold ``thr``."""
    log.debug("%s: value(s) %s within a decade of the rank threshold %.3g: the rank "
              "decision is fragile (a near-singular pose)", what,
              ", ".join(f"{x:.3g}" for x in near), thr)


def motion_scale(length: float) -> FloatArray:
    """(6,) the size of [ux uy uz rx ry rz]: 1 for translations [m], ``length`` for rotations."""
    return np.array([1.0, 1.0, 1.0, length, length, length])


def scaled_rows(C: FloatArray, col_scale: FloatArray, what: str = "rank") -> FloatArray:
    """Scale columns, clear round-off entries, drop empty rows, normalise the others.

    Args:
        C: (m, n) equations.
        col_scale: (n,) characteristic size of each coordinate (1 for a length [m], a
            robot length for an angle [rad]).
        what: what the equations are for, in the error.

    Raises:
        ModelError: equations that are not finite. Refused first: the clearing compares
            with the largest entry, and against a NaN every comparison is false, so a
            row with a NaN would be dropped as empty, unseen.
    """
    Cs, norms, keep = scaled_parts(C, col_scale, what)
    return Cs[keep] / norms[keep, None]


def scaled_parts(C: FloatArray, col_scale: FloatArray, what: str = "rank"
                 ) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """:func:`scaled_rows` before its rows are dropped and normalised, at one or many poses.

    Args:
        C: (..., m, n) equations (leading axes: poses, each scaled on its own).
        col_scale: (..., n) characteristic size of each coordinate.
        what: what the equations are for, in the error.

    Returns:
        The scaled equations with round-off entries cleared (..., m, n), their rows' norms
        (..., m), and the rows :func:`scaled_rows` keeps (..., m).

    Raises:
        ModelError: equations that are not finite (see :func:`scaled_rows`).
    """
    if not np.all(np.isfinite(C)):
        raise ModelError(f"{what}: the equations are not finite (a NaN or inf in the "
                         f"geometry)")
    Cs = C * col_scale[..., None, :]
    mag = np.abs(Cs)
    big = mag.max(axis=(-2, -1), initial=0.0)  # per pose
    Cs[mag <= 1e-13 * big[..., None, None]] = 0.0
    norms = np.sqrt(np.add.reduce(Cs * Cs, axis=-1))  # np.linalg.norm's sums, without its checks
    return Cs, norms, norms > 1e-10 * big[..., None]
