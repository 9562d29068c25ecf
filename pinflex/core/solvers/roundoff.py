"""How far rounding can move a computed frequency: the first-order estimate of a mode's error.

Used to warn about a finely meshed full model (:mod:`pinflex.analysis`) and to keep the
Sturm check of a sparse solve clear of its own rounding (:mod:`pinflex.core.solvers.sturm`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

UNIT_ROUNDOFF = float(np.finfo(np.float64).eps) / 2.0
"""Relative rounding of one double-precision operation."""


def roundoff_estimates(K: Any, M: Any, omega2: FloatArray, shapes: FloatArray) -> FloatArray:
    """First-order relative frequency error of each mode from rounding ``K`` and ``M``.

    ``u (|x|^T |K| |x| + omega^2 |x|^T |M| |x|) / (2 omega^2)`` for an M-normalised shape
    ``x``: the change of its frequency if every entry of ``K`` and ``M`` were off by its
    own size times the unit round-off ``u``. A finely meshed full model holds stiffness
    entries that grow as the cube of the element count while its low modes' stiffness
    does not; there this is what its frequencies can be trusted to. Measured against the
    converged frequencies of the bundled robots' full meshes where round-off dominates
    (the 3T1R with 100 to 400 elements per link, the five-bar with 1000 and 2000, the
    2-PRRR with 1000, the 6-UPS with 400 and 1000; 8 modes, solved sparse): the error was
    0.01 to 0.3 times it, except the 3T1R with 100 elements, whose largest error (2.2e-6)
    was 1.04 times its estimate on one mode. An estimate, not a bound.

    Args:
        K: (N, N) stiffness, dense or scipy.sparse.
        M: (N, N) mass.
        omega2: (n,) eigenvalues [rad^2/s^2].
        shapes: (N, n) their M-normalised shapes.

    Returns:
        (n,) estimates (inf for a zero frequency).
    """
    X = np.abs(shapes)
    aK = abs(K) if sp.issparse(K) else np.abs(K)
    aM = abs(M) if sp.issparse(M) else np.abs(M)
    theta = np.maximum(omega2, 0.0)
    num = np.einsum("ij,ij->j", X, aK @ X) + theta * np.einsum("ij,ij->j", X, aM @ X)
    with np.errstate(divide="ignore"):
        return np.asarray(UNIT_ROUNDOFF * num / (2.0 * theta), dtype=float)
