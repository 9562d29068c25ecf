#!/usr/bin/env python3
"""Study: accuracy per DOF of Craig-Bampton links with and without residual vectors.

Not the pipeline: a measurement that says where the automatic reduction could go. Each
meshed link of the robot (as a user meshes it, at its home pose) is reduced onto its
attachment nodes in two ways, and the robot is assembled and solved with every link
reduced alike:

* ``CB k``: the constraint modes and the first ``k`` fixed-interface modes (what
  ``reduce="auto"`` assembles when it keeps ``k`` modes per link);
* ``+X r``: the same, plus ``r`` residual vectors: the interior's static response to the
  inertia of the constraint modes, ``X = F_r B`` with ``B = M_ii Psi + M_ib`` and the
  residual flexibility ``F_r = K_ii^-1 - Phi_k Lambda_k^-1 Phi_k^T`` (K- and M-orthogonal to
  the kept modes; the ``r`` directions of largest ``X^T K_ii X``). Their first-order term is
  the error bound's ``E`` (:class:`pinflex.core.structure.LinkReduction`): these vectors
  represent what that bound measures. Within the link they are made K- and M-orthogonal, so
  the stiffness keeps its diagonal block (the same eigensolver path).

Printed per variant: DOFs, the largest relative deviation of the first 10 frequencies
from the full mesh, and the time of one assembly and eigensolve (best of 20, assembly plan
cached, one BLAS thread).

    python benchmarks/study_residual_modes.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_speed import N, user_copy  # noqa: E402

import pinflex  # noqa: E402
from pinflex._blas import one_blas_thread  # noqa: E402
from pinflex.core.assembly import assemble  # noqa: E402
from pinflex.core.assembly.links import local_link_matrices  # noqa: E402
from pinflex.core.solvers.modal import solve  # noqa: E402
from pinflex.core.structure import Beam, Structure, evolve  # noqa: E402
from pinflex.options import Options  # noqa: E402
from pinflex.robot.pose import solve_pose  # noqa: E402
from pinflex.robot.structure import structure_at  # noqa: E402

CASES = (("stewart", 10, (6, 8, 12)), ("fivebar", 20, (4, 6, 12)))
"""Robot, elements per link as the user writes them, fixed-interface modes per link."""
RESIDUAL = (0, 4, 6, 12)
"""Residual vectors per link (12 = all: one per boundary DOF of a two-node link)."""


def reduced(meshed: Beam, like: Beam, k: int, r: int) -> Beam:
    """``like`` (a reduced link) with ``k`` fixed-interface modes and ``r`` residual vectors."""
    K, M = local_link_matrices(meshed)
    nodes = [int(np.argmin(np.linalg.norm(meshed.nodes - p, axis=1))) for p in like.nodes]
    b = np.array([6 * i + d for i in nodes for d in range(6)])
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    Kii, Mii = K[np.ix_(i, i)], M[np.ix_(i, i)]
    fac = sla.cho_factor(Kii)
    psi = -sla.cho_solve(fac, K[np.ix_(i, b)])
    w2, phi = sla.eigh(Kii, Mii)
    cols = [phi[:, :k]]
    if r:
        B = Mii @ psi + M[np.ix_(i, b)]
        X = sla.cho_solve(fac, B) - phi[:, :k] @ ((phi[:, :k].T @ B) / w2[:k, None])
        _, V = np.linalg.eigh(X.T @ Kii @ X)
        X = X @ V[:, ::-1][:, :r]
        X = X / np.sqrt(np.einsum("ij,ij->j", X, Mii @ X))  # unit mass: a fair rank test
        Mx = X.T @ Mii @ X
        mu, U = np.linalg.eigh(0.5 * (Mx + Mx.T))
        keep = mu > 1e-12 * mu.max()
        W = X @ (U[:, keep] / np.sqrt(mu[keep]))
        Kx = W.T @ Kii @ W
        _, Y = np.linalg.eigh(0.5 * (Kx + Kx.T))
        cols.append(W @ Y)
    R = np.hstack(cols)
    T = np.zeros((K.shape[0], b.size + R.shape[1]))
    T[b, np.arange(b.size)] = 1.0
    T[np.ix_(i, np.arange(b.size))] = psi
    T[np.ix_(i, b.size + np.arange(R.shape[1]))] = R
    Kr, Mr = T.T @ K @ T, T.T @ M @ T
    Kr, Mr = 0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T)
    nb = b.size
    Kr[:nb, nb:] = Kr[nb:, :nb] = 0.0  # zero to round-off: constraint modes
    Kr[nb:, nb:] = np.diag(np.diag(Kr[nb:, nb:]))  # K-orthogonal interior vectors
    return evolve(like, local_K=Kr, local_M=Mr, n_internal=R.shape[1], recovery=None,
                  reduction=None)


def measure(s: Structure, plans: dict) -> tuple[np.ndarray, int, float]:
    a = assemble(s, "exact", plans=plans)
    f = solve(a.K, a.M, N, a.mechanisms, check_symmetric=False).frequencies_hz
    ts = []
    for _ in range(20):
        t = time.perf_counter()
        a = assemble(s, "exact", plans=plans)
        solve(a.K, a.M, N, a.mechanisms, check_symmetric=False)
        ts.append(time.perf_counter() - t)
    return f, a.n, min(ts)


def main() -> None:
    tmp = Path(tempfile.mkdtemp())
    for name, el, ks in CASES:
        robot = pinflex.load(user_copy(name, el, tmp))
        q = solve_pose(robot, None).q
        full = structure_at(robot, q, Options(reduce=False))
        red = structure_at(robot, q, Options())
        meshed = {b.name: b for b in full.beams}
        plans: dict = {}
        with one_blas_thread():
            f_full, n_full, t_full = measure(full, plans)
            print(f"{name}: {el} elements per link, {N} modes; full mesh {n_full} DOFs "
                  f"({t_full * 1e3:.2f} ms); deviation from it, DOFs, assembly + eigensolve")
            for k in ks:
                row = []
                for r in RESIDUAL:
                    s = evolve(red, beams=tuple(reduced(meshed[b.name], b, k, r)
                                                if b.reduction is not None else b
                                                for b in red.beams))
                    f, n, t = measure(s, plans)
                    dev = float(np.max(np.abs(f / f_full - 1)))
                    row.append(f"{'CB' if r == 0 else f'+X{r}'} {dev:.1e} ({n}, "
                               f"{t * 1e3:.2f} ms)")
                print(f"  k={k:2d}: " + "; ".join(row))


if __name__ == "__main__":
    main()
