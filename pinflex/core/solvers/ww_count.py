"""The Wittrick-Williams algorithm: every natural frequency below a bound, none missed.

``J(omega) = J0(omega) + s{K(omega)}``: the number of natural frequencies below ``omega``
is the clamped-clamped count of the members plus the number of negative eigenvalues of
the assembled dynamic stiffness (its Sylvester inertia, from an LDL^T factorisation).
Bisection on ``J`` brackets each frequency (Wittrick & Williams 1971).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.linalg

from pinflex.errors import AnalysisError

__all__ = ["mode_shape", "negative_eigenvalue_count", "wittrick_williams"]


def negative_eigenvalue_count(K: np.ndarray) -> int:
    """Count the negative eigenvalues of a symmetric matrix (Sylvester inertia).

    Uses the Bunch-Kaufman LDL^T factorisation (``scipy.linalg.ldl``); ``D`` has 1x1 and 2x2
    blocks, a 2x2 block contributing one negative eigenvalue if its determinant is negative and
    two if its determinant is positive and its trace negative.

    Args:
        K: (n, n) symmetric real matrix.

    Returns:
        The count of strictly negative eigenvalues.

    Raises:
        AnalysisError: The matrix has non-finite entries.

    """
    k = np.asarray(K, dtype=float)
    if k.size == 0:
        return 0
    if not np.all(np.isfinite(k)):
        raise AnalysisError("dynamic stiffness: matrix has non-finite entries")
    _, d, _ = scipy.linalg.ldl(k, lower=True)
    n = d.shape[0]
    count = 0
    i = 0
    while i < n:
        if i + 1 < n and d[i + 1, i] != 0.0:
            a, b, c = d[i, i], d[i + 1, i], d[i + 1, i + 1]
            det = a * c - b * b
            if det < 0.0:
                count += 1
            elif a + c < 0.0:
                count += 2
            i += 2
        else:
            count += int(d[i, i] < 0.0)
            i += 1
    return count


def wittrick_williams(
    assemble_K: Callable[[float], np.ndarray],
    j0_total: Callable[[float], int],
    n_modes: int | None = None,
    omega_max: float | None = None,
    tol: float = 1e-10,
    omega_start: float = 1.0,
    omega_floor: float | None = None,
) -> np.ndarray:
    """Find the natural frequencies of a structure of continuous members, none missed.

    ``J(omega) = j0_total(omega) + s{assemble_K(omega)}`` is the number of natural
    frequencies strictly below ``omega``; each frequency is bracketed and bisected. Repeated
    frequencies are returned repeated. Cost: one assembly and one LDL^T per evaluation, about
    ``log2(1/tol)`` evaluations per frequency.

    Args:
        assemble_K: ``omega [rad/s] -> (n, n)`` symmetric dynamic stiffness of the structure
            with supports and joint constraints already applied.
        j0_total: ``omega -> `` sum over members of their clamped-clamped counts.
        n_modes: Return the first ``n_modes`` frequencies.
        omega_max: Or return every frequency below ``omega_max`` [rad/s].
        tol: Relative tolerance on each frequency.
        omega_start: First trial frequency [rad/s] when searching an upper bracket for
            ``n_modes`` (doubled until enough frequencies are below it).
        omega_floor: Bisection stops below this frequency [rad/s] (default ``1e-6`` times
            the upper bracket): zero-frequency (rigid-body) modes come out as values below
            it. Counts are unreliable anyway below about
            ``sqrt(eps * ||K(0)|| / ||M||)``, where ``omega^2 M`` is lost in the rounding of
            the static stiffness.

    Returns:
        (k,) natural frequencies [Hz], ascending.

    Raises:
        AnalysisError: Neither or both of ``n_modes`` and ``omega_max`` given, or no upper
            bracket found.

    """
    cache: dict[float, int] = {0.0: 0}

    def count(omega: float) -> int:
        if omega not in cache:
            cache[omega] = int(j0_total(omega)) + negative_eigenvalue_count(assemble_K(omega))
        return cache[omega]

    if omega_max is not None and n_modes is None:
        hi = float(omega_max)
        n = count(hi)
    elif n_modes is not None and omega_max is None:
        n = int(n_modes)
        hi = float(omega_start)
        for _ in range(200):
            if count(hi) >= n:
                break
            hi *= 2.0
        else:
            raise AnalysisError(f"wittrick_williams: no upper bound found for {n} modes")
    else:
        raise AnalysisError("wittrick_williams: give exactly one of n_modes and omega_max")
    floor = 1e-6 * hi if omega_floor is None else float(omega_floor)
    freqs = np.empty(n)
    for k in range(1, n + 1):
        up = min(w for w, j in cache.items() if j >= k)
        lo = max(w for w, j in cache.items() if j < k and w < up)  # robust to rounding
        while up - lo > tol * up and up > floor:
            mid = 0.5 * (lo + up)
            if count(mid) >= k:
                up = mid
            else:
                lo = mid
        freqs[k - 1] = 0.5 * (lo + up) / (2.0 * math.pi)
    return freqs


def mode_shape(K: np.ndarray) -> np.ndarray:
    """Return the null vector of a dynamic stiffness evaluated at a natural frequency.

    Args:
        K: (n, n) symmetric dynamic stiffness at (a converged estimate of) a natural
            frequency.

    Returns:
        (n,) unit vector, eigenvector of the eigenvalue of smallest magnitude, largest entry
        positive. For a mode in which every node is still (a member clamped-clamped mode) the
        nodal shape is meaningless; the member's interior carries the motion.

    """
    w, v = np.linalg.eigh(np.asarray(K, dtype=float))
    vec = v[:, int(np.argmin(np.abs(w)))]
    return vec if vec[np.argmax(np.abs(vec))] > 0 else -vec
