"""A damped Newton (Levenberg-Marquardt) run on many configurations at once.

Each configuration (a row of ``Q``) has its own damping, steps and stopping, exactly as
if it were solved alone; only the arithmetic is shared: the residuals and Jacobians of
the configurations still iterating come from one call each, and the normal equations
are formed by numpy's stacked ``matmul``, which runs the same kernel on each matrix of
the stack. A configuration's answer is therefore the same, bit for bit, alone or in a
batch, and does not depend on the others. A map closes the loops of its poses this way
(:func:`pinflex.robot.pose.solve_poses`); one configuration runs the same operations
without the batch's bookkeeping.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dgesv

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Problem:
    """What the configurations of a batch share.

    Attributes:
        residuals: ``(Q, index)`` -> (k, m) residuals at each configuration of ``Q``
            (k, nq); ``index`` (k,) says which configurations of the batch they are.
        jacobians: ``(Q, index)`` -> (k, m, nf) their Jacobians over the velocities solved
            for (the others are held).
        step: ``(Q, DV)`` with ``DV`` (k, nf) -> (k, nq) the configurations moved by
            ``DV`` (the held velocities 0).
        w: (m,) weights of the residual rows (the cost is ``|w r|^2``).
        tol: converged when every ``|w r|`` is below it.
        max_iter: Jacobians per configuration at most.
    """

    residuals: Callable[[FloatArray, NDArray[np.intp]], FloatArray]
    jacobians: Callable[[FloatArray, NDArray[np.intp]], FloatArray]
    step: Callable[[FloatArray, FloatArray], FloatArray]
    w: FloatArray
    tol: float
    max_iter: int


def newton_many(problem: Problem, Q0: FloatArray
                ) -> tuple[FloatArray, FloatArray, list[np.linalg.LinAlgError | None]]:
    """Close each configuration of ``Q0`` (k, nq) by the damped Newton of ``problem``.

    Marquardt's damping ``lam (1 + diag H)`` on the Gauss-Newton matrix ``H``; ``lam``
    starts at 1e-6, is divided by 10 after a step that lowers the cost (down to 1e-12)
    and multiplied by 10 after one that does not; a configuration stops when converged,
    after ``max_iter`` Jacobians, or when ``lam`` passes 1e12 (no step lowers its cost).

    Returns:
        The last configurations (k, nq), their residuals (k, m), and per configuration
        the singular-matrix error that stopped it, or None (its row then holds where it
        stopped).
    """
    p = problem
    Q = np.array(Q0, dtype=float)
    k = Q.shape[0]
    R = p.residuals(Q, np.arange(k))
    failed: list[np.linalg.LinAlgError | None] = [None] * k
    if R.shape[1] == 0:
        return Q, R, failed
    if k == 1:
        return _newton_one(p, Q, R)
    w_rows = p.w[:, None]
    WR = p.w * R
    it = _Iterating(np.arange(k), Q, R, WR, np.add.reduce(WR * WR, axis=1), np.full(k, 1e-6))
    count = 0  # Jacobians so far (the same for every configuration still iterating)
    while True:
        # going on: not converged, some step still lowered the cost (lam passes 1e12 when
        # none does, or on a singular matrix), Jacobians left
        going = (np.maximum.reduce(np.abs(it.WR), axis=1) >= p.tol) & (it.lam <= 1e12)
        if count >= p.max_iter:
            going[:] = False
        if not going.all():  # some stop: their rows are final
            Q[it.at], R[it.at] = it.Q, it.R
            it.keep(going)
            if not it.at.size:
                return Q, R, failed
        count += 1
        H, G = _normal(p.jacobians(it.Q, it.at), it.WR, w_rows)
        DV = np.empty(G.shape)
        singular = _steps(H.copy(), G, it.lam, DV, range(it.at.size))
        for i, exc in singular:  # this configuration only: it stops
            failed[it.at[i]], it.lam[i] = exc, np.inf
        trying = np.flatnonzero(np.isfinite(it.lam)) if singular else None  # None: all
        if trying is None or trying.size:
            _try(p, it, H, G, DV, trying, failed)


@dataclass
class _Iterating:
    """The configurations of a batch still iterating, their rows compacted.

    Attributes:
        at: (a,) which configurations of the batch they are.
        Q: (a, nq) their configurations. R: (a, m) their residuals.
        WR: (a, m) their weighted residuals ``w r``. cost: (a,) ``|w r|^2``.
        lam: (a,) their damping (inf: stopped on a singular matrix).
    """

    at: NDArray[np.intp]
    Q: FloatArray
    R: FloatArray
    WR: FloatArray
    cost: FloatArray
    lam: FloatArray

    def keep(self, rows: NDArray[np.bool_]) -> None:
        """Keep the ``rows`` only (the others have stopped)."""
        self.at = self.at[rows]
        self.Q, self.R, self.WR = self.Q[rows], self.R[rows], self.WR[rows]
        self.cost, self.lam = self.cost[rows], self.lam[rows]


def _try(p: Problem, it: _Iterating, H: FloatArray, G: FloatArray, DV: FloatArray,
         trying: NDArray[np.intp] | None, failed: list[np.linalg.LinAlgError | None]) -> None:
    """Take the steps ``DV`` of the rows ``trying`` of ``it`` (None: all), in place.

    A step that lowers its configuration's cost is taken (its row of ``it`` updated,
    ``lam`` divided by 10); one that does not is damped more (``lam`` times 10) and tried
    again, until ``lam`` passes 1e12. ``H`` (a, nf, nf) and ``G`` (a, nf) are the rows'
    normal equations, ``failed`` the batch's singular-matrix errors (set here).
    """
    at, lam = it.at, it.lam
    rows = slice(None) if trying is None else trying
    Qn = p.step(it.Q[rows], DV[rows])
    Rn = p.residuals(Qn, at[rows])
    todo = np.arange(at.size) if trying is None else trying
    while True:
        WRn = p.w * Rn
        cn = np.add.reduce(WRn * WRn, axis=1)
        better = cn < it.cost[todo]
        took = todo[better]
        it.Q[took], it.R[took], it.WR[took], it.cost[took] = Qn[better], Rn[better], \
            WRn[better], cn[better]
        lam[took] = np.maximum(lam[took] / 10.0, 1e-12)
        lam[todo[~better]] *= 10.0
        todo = todo[~better & (lam[todo] <= 1e12)]
        if not todo.size:
            return
        for i, exc in _steps(H[todo], G, lam[todo], DV, todo):
            failed[at[i]], lam[i] = exc, np.inf
        todo = todo[np.isfinite(lam[todo])]
        if not todo.size:
            return
        Qn = p.step(it.Q[todo], DV[todo])
        Rn = p.residuals(Qn, at[todo])


def _newton_one(p: Problem, Q: FloatArray, R: FloatArray
                ) -> tuple[FloatArray, FloatArray, list[np.linalg.LinAlgError | None]]:
    """:func:`newton_many` of one configuration (``Q`` (1, nq), its residual ``R``).

    The same operations on the same arrays (of one row), without the bookkeeping of a
    batch: the same answer, bit for bit (tests/test_newton.py).
    """
    index = np.zeros(1, dtype=np.intp)
    w, w_rows = p.w, p.w[:, None]
    WR = w * R
    cost = np.add.reduce(WR * WR, axis=1)
    lam = 1e-6
    for _ in range(p.max_iter):
        if np.maximum.reduce(np.abs(WR), axis=1)[0] < p.tol:
            break
        H, G = _normal(p.jacobians(Q, index), WR, w_rows)
        while True:
            A = _damped(H.copy(), lam)
            try:
                DV = -_solve(A[0], G[0])[None]
            except np.linalg.LinAlgError as exc:
                return Q, R, [exc]
            Qn = p.step(Q, DV)
            Rn = p.residuals(Qn, index)
            WRn = w * Rn
            cn = np.add.reduce(WRn * WRn, axis=1)
            if cn[0] < cost[0]:
                Q, R, WR, cost = Qn, Rn, WRn, cn
                lam = max(lam / 10.0, 1e-12)
                break
            lam *= 10.0
            if lam > 1e12:  # no step lowers its cost
                return Q, R, [None]
    return Q, R, [None]


def _normal(J: FloatArray, WR: FloatArray, w_rows: FloatArray
            ) -> tuple[FloatArray, FloatArray]:
    """The Gauss-Newton ``H`` (k, nf, nf) and ``G`` (k, nf) of ``J`` (k, m, nf), ``w r``.

    ``[w J | w r]^T [w J | w r]``: H = J^T J and G = J^T r by one symmetric product per
    configuration (BLAS syrk, which packs its operands: the same result wherever a
    configuration's rows are in memory; the gemv of J^T r is not).
    """
    k, m, nf = J.shape
    Jr = np.empty((k, m, nf + 1))
    np.multiply(w_rows, J, out=Jr[:, :, :nf])
    Jr[:, :, nf] = WR
    HG = np.matmul(Jr.transpose(0, 2, 1), Jr)
    return HG[:, :nf, :nf], HG[:, :nf, nf]


def _damped(A: FloatArray, lam: FloatArray | float) -> FloatArray:
    """``A`` (r, n, n), contiguous, with ``lam (1 + diag A)`` added to its diagonal."""
    d = A.reshape(A.shape[0], -1)[:, :: A.shape[1] + 1]  # a view: A is contiguous
    d += (lam[:, None] if isinstance(lam, np.ndarray) else lam) * (1.0 + d)
    return A


def _steps(A: FloatArray, G: FloatArray, lam: FloatArray, DV: FloatArray,
           rows: Iterable[int]) -> list[tuple[int, np.linalg.LinAlgError]]:
    """The damped steps ``DV[i] = -(H + lam (1 + diag H))^-1 G[i]`` of the ``rows``.

    ``A`` (r, nf, nf) holds the rows' ``H`` (a copy: damped in place), ``lam`` (r,) their
    damping. Returns the rows whose matrix is singular, with the error.
    """
    _damped(A, lam)
    singular = []
    for t, i in enumerate(rows):
        try:
            DV[i] = -_solve(A[t], G[i])
        except np.linalg.LinAlgError as exc:
            singular.append((i, exc))
    return singular


def _solve(A: FloatArray, b: FloatArray) -> FloatArray:
    """``A^-1 b`` by LAPACK's LU (dgesv, as ``np.linalg.solve``, without its checks).

    1 us against 6 us for a small system; a singular ``A`` raises as numpy does.
    """
    if A.size:
        _, _, x, info = dgesv(A, b)
        if info == 0:
            return cast("FloatArray", x)
    return cast("FloatArray", np.linalg.solve(A, b))  # empty, or singular: numpy raises
