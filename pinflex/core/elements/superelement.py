"""Super-elements: checks of a link's 12x12 stiffness and mass matrices.

A super-element replaces a link's beam element by matrices exported from a finite-element
code after reduction onto the link's two end nodes. DOFs: ``[ux uy uz rx ry rz]`` of end 1
then end 2, in the link frame, SI units (N/m, N, N m; kg, kg m, kg m^2). The files are read
by :mod:`pinflex.io.matrices`; this module checks the physics (size, symmetry, definiteness,
rigid-body modes).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pinflex.errors import ModelError

__all__ = ["check_superelement", "rigid_body_modes"]

FloatArray = NDArray[np.float64]

#: Tolerances of :func:`check_superelement`.
SYMMETRY_TOL = 1e-8
PSD_TOL = 1e-9
PD_TOL = 1e-12
RIGID_TOL = 1e-6

_MOTIONS = (
    "translation along x",
    "translation along y",
    "translation along z",
    "rotation about x",
    "rotation about y",
    "rotation about z",
)

_MOVED = ("K_NAMES", "M_NAMES", "load_superelement", "read_dmig", "read_harwell_boeing",
          "read_matrix")


def __getattr__(name: str) -> Any:
    """The file readers moved to :mod:`pinflex.io.matrices`; old imports keep working."""
    if name in _MOVED:
        from pinflex.io import matrices

        return getattr(matrices, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------- checks


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rigid_body_modes(end1: ArrayLike, end2: ArrayLike) -> FloatArray:
    """Return the rigid-body displacement matrix of a two-node link.

    Column ``j`` is the nodal displacement produced by a unit translation (``j < 3``) or
    a unit small rotation about the link-frame origin (``j >= 3``): at node ``i`` at ``p_i``,
    ``u_i = t + r x p_i = t - skew(p_i) r`` and ``theta_i = r``.

    Args:
        end1: (3,) position of end 1 [m] in the link frame.
        end2: (3,) position of end 2 [m].

    Returns:
        (12, 6) matrix.

    """
    r = np.zeros((12, 6))
    for node, pos in enumerate((end1, end2)):
        p = np.asarray(pos, dtype=float).reshape(3)
        r[6 * node : 6 * node + 3, :3] = np.eye(3)
        r[6 * node : 6 * node + 3, 3:] = -_skew(p)
        r[6 * node + 3 : 6 * node + 6, 3:] = np.eye(3)
    return r


def _check_shape_and_symmetry(a: FloatArray, what: str, source: str) -> FloatArray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2:
        raise ModelError(f"{source}: {what} has {a.ndim} dimensions, expected a 12x12 matrix")
    if a.shape != (12, 12):
        raise ModelError(f"{source}: {what} is {a.shape[0]}x{a.shape[1]}, expected 12x12")
    if not np.all(np.isfinite(a)):
        raise ModelError(f"{source}: {what} has non-finite entries")
    scale = float(np.max(np.abs(a)))
    if scale == 0.0:
        raise ModelError(f"{source}: {what} is zero")
    asym = float(np.max(np.abs(a - a.T)))
    if asym > SYMMETRY_TOL * scale:
        raise ModelError(
            f"{source}: {what} is not symmetric (max |A - A^T| / max |A| = {asym / scale:.1e} "
            f"> {SYMMETRY_TOL:g})"
        )
    return 0.5 * (a + a.T)


def check_superelement(
    K: ArrayLike, M: ArrayLike, end1: ArrayLike, end2: ArrayLike, source: str
) -> None:
    """Validate a super-element's matrices.

    Checks, in order: both are 12x12, finite, symmetric within ``1e-8`` relative; ``K`` is
    positive semi-definite (no eigenvalue below ``-1e-9 * max``); ``M`` is positive definite
    (smallest eigenvalue above ``1e-12 * max``); ``K`` has the six rigid-body modes of a free
    link whose ends are at ``end1``, ``end2``: ``||K r|| <= 1e-6 ||K|| ||r||`` for each
    rigid motion ``r`` (columns of :func:`rigid_body_modes`; 2-norms).

    Args:
        K: (12, 12) stiffness [N/m, N, N m].
        M: (12, 12) mass [kg, kg m, kg m^2].
        end1: (3,) position of end 1 [m] in the link frame.
        end2: (3,) position of end 2 [m] in the link frame.
        source: Name of the file or link used in messages.

    Raises:
        ModelError: A check fails; the message names ``source`` and the defect.

    """
    k = _check_shape_and_symmetry(np.asarray(K, dtype=float), "K", source)
    m = _check_shape_and_symmetry(np.asarray(M, dtype=float), "M", source)
    wk = np.linalg.eigvalsh(k)
    if wk[0] < -PSD_TOL * max(abs(wk[-1]), abs(wk[0])):
        raise ModelError(
            f"{source}: K is not positive semi-definite (eigenvalue {wk[0]:.3e}, largest "
            f"{wk[-1]:.3e})"
        )
    wm = np.linalg.eigvalsh(m)
    if wm[0] <= PD_TOL * abs(wm[-1]):
        raise ModelError(
            f"{source}: M is not positive definite (smallest eigenvalue {wm[0]:.3e}, largest "
            f"{wm[-1]:.3e})"
        )
    r = rigid_body_modes(end1, end2)
    k_norm = float(np.linalg.norm(k, 2))
    for j, motion in enumerate(_MOTIONS):
        residual = float(np.linalg.norm(k @ r[:, j]))
        bound = RIGID_TOL * k_norm * float(np.linalg.norm(r[:, j]))
        if not residual <= bound:
            ratio = residual / (k_norm * float(np.linalg.norm(r[:, j])))
            raise ModelError(
                f"{source}: K resists the rigid {motion} of a link with ends at "
                f"{_fmt_point(end1)} and {_fmt_point(end2)} m (|K r| / |K||r| = {ratio:.1e} "
                f"> {RIGID_TOL:g}); check units (m, N, kg), end positions and DOF order "
                "[ux uy uz rx ry rz] of end 1 then end 2"
            )


def _fmt_point(p: ArrayLike) -> str:
    v = np.asarray(p, dtype=float).reshape(3)
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"

