#!/usr/bin/env python3
"""Study: accuracy per DOF of Craig-Bampton links with and without residual vectors.

A measurement of the method behind the automatic reduction's residual vectors
(:func:`pinflex.core.families.residual_model`, which the sizing uses where they save DOFs),
made here independently of it, by projecting each link's own mesh. Each meshed link of
the robot (as a user meshes it, at its home pose) is reduced onto its attachment nodes in
two ways, and the robot is assembled and solved with every link reduced alike:

* ``CB k``: the constraint modes and the first ``k`` fixed-interface modes (what
  ``reduce=k`` assembles);
* ``+X r``: the same, plus ``r`` residual vectors: the interior's static response to the
  inertia of the constraint modes, ``X = F_r B`` with ``B = M_ii Psi + M_ib`` and the
  residual flexibility ``F_r = K_ii^-1 - Phi_k Lambda_k^-1 Phi_k^T`` (K- and M-orthogonal to
  the kept modes; the ``r`` directions of largest ``X^T K_ii X``). Their first-order term is
  the error bound's ``E`` (:class:`pinflex.core.structure.LinkReduction`): these vectors
  represent what that bound measures. Within the link they are made K- and M-orthogonal, so
  the stiffness keeps its diagonal block (the same eigensolver path).

Printed per variant: DOFs, the largest relative deviation of the first 10 frequencies
from the full mesh, and the time of one assembly and eigensolve (best of 20, assembly plan
cached, one BLAS thread). Then, for one variant per robot, the error bound such links
would state (:func:`residual_bound`: the interior residual from three pose-independent
forms per link, checked against the residual computed on the links' meshes, put into the
automatic reduction's bound) against the actual deviation.

    python benchmarks/study_residual_modes.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_speed import N, user_copy  # noqa: E402

import pinflex  # noqa: E402
from pinflex._blas import one_blas_thread  # noqa: E402
from pinflex.core.assembly import assemble  # noqa: E402
from pinflex.core.assembly.links import local_link_matrices  # noqa: E402
from pinflex.core.autoreduce import ROUNDOFF, _bound  # noqa: E402
from pinflex.core.solvers.modal import solve  # noqa: E402
from pinflex.core.structure import Beam, Structure, evolve  # noqa: E402
from pinflex.options import Options  # noqa: E402
from pinflex.robot.pose import solve_pose  # noqa: E402
from pinflex.robot.structure import structure_at  # noqa: E402

CASES = (("stewart", 10, (6, 8, 12)), ("fivebar", 20, (4, 6, 12)))
"""Robot, elements per link as the user writes them, fixed-interface modes per link."""
RESIDUAL = (0, 4, 6, 12)
"""Residual vectors per link (12 = all: one per boundary DOF of a two-node link)."""
BOUND = {"stewart": (6, 6), "fivebar": (4, 12)}
"""(k, r) per robot whose error bound is checked."""


@dataclass(frozen=True)
class Link:
    """What the bound of one reduced link needs (local axes).

    ``E``, ``E1``, ``E2``: (nb, nb) sums over the fixed-interface modes not kept of
    ``c_j^T c_j / omega_j^(2, 4, 6)``, ``c_j = phi_j^T B``; ``V``: (nb, r) the residual
    vectors' boundary directions (their amplitudes ``a = V zeta``); ``cut``: the first
    fixed-interface eigenvalue not kept.
    """

    K: np.ndarray
    M: np.ndarray
    T: np.ndarray
    interior: np.ndarray
    factor: tuple
    E: np.ndarray
    E1: np.ndarray
    E2: np.ndarray
    V: np.ndarray
    cut: float


def reduced(meshed: Beam, like: Beam, k: int, r: int) -> tuple[Beam, Link]:
    """``like`` (a reduced link) with ``k`` fixed-interface modes and ``r`` residual vectors.

    The residual vectors in the fixed-interface modal basis are ``X = diag(1/omega^2) c``
    over the modes not kept (``F_r B``); their ``r`` directions of largest ``E = X^T K X``,
    made K- and M-orthogonal: ``V`` solves ``E v = mu E1 v`` (``E1 = X^T M X``).
    """
    K, M = local_link_matrices(meshed)
    nodes = [int(np.argmin(np.linalg.norm(meshed.nodes - p, axis=1))) for p in like.nodes]
    b = np.array([6 * i + d for i in nodes for d in range(6)])
    i = np.setdiff1d(np.arange(K.shape[0]), b)
    Kii, Mii = K[np.ix_(i, i)], M[np.ix_(i, i)]
    fac = sla.cho_factor(Kii)
    psi = -sla.cho_solve(fac, K[np.ix_(i, b)])
    w2, phi = sla.eigh(Kii, Mii)
    c = phi.T @ (Mii @ psi + M[np.ix_(i, b)])  # (n_i, nb)
    t, wt = c[k:], w2[k:, None]
    E, E1, E2 = t.T @ (t / wt), t.T @ (t / wt**2), t.T @ (t / wt**3)
    V = np.zeros((b.size, 0))
    if r:
        U = np.linalg.eigh(E)[1][:, ::-1][:, :r]
        V = U @ sla.eigh(U.T @ E @ U, U.T @ E1 @ U)[1]
    nb = b.size
    T = np.zeros((K.shape[0], nb + k + V.shape[1]))
    T[b, np.arange(nb)] = 1.0
    T[np.ix_(i, np.arange(nb))] = psi
    T[np.ix_(i, nb + np.arange(k))] = phi[:, :k]
    T[np.ix_(i, nb + k + np.arange(V.shape[1]))] = phi[:, k:] @ ((t / wt) @ V)
    Kr, Mr = T.T @ K @ T, T.T @ M @ T
    Kr, Mr = 0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T)
    Kr[:nb, nb:] = Kr[nb:, :nb] = 0.0  # zero to round-off: constraint modes
    Kr[nb:, nb:] = np.diag(np.diag(Kr[nb:, nb:]))  # K-orthogonal interior vectors
    beam = evolve(like, local_K=Kr, local_M=Mr, n_internal=T.shape[1] - nb, recovery=None,
                  reduction=None)
    cut = float(w2[k]) if k < w2.size else float("inf")
    return beam, Link(K, M, T, i, fac, E, E1, E2, V, cut)


def residual_bound(s: Structure, links: dict[str, Link], k: int, f_full: np.ndarray
                   ) -> str:
    """The residual of each mode, directly on the links' meshes and by the formula.

    Per link, with the boundary motion ``u``, the residual amplitudes ``a = V zeta`` and
    ``d = a - theta u``: ``||r||^2 = d^T E d - 2 theta d^T E1 a + theta^2 a^T E2 a``, the
    interior residual's ``K_ii^-1`` norm (the modes kept and the residual vectors carry
    none of it, Galerkin). With ``q = ||r||^2 / theta^2`` in place of ``u^T E u``,
    :func:`pinflex.core.autoreduce.error_estimates`'s bound applies unchanged.
    """
    a = assemble(s, "exact")
    eig = solve(a.K, a.M, N, a.mechanisms, check_symmetric=False)
    theta, raw = eig.omega2, a.T @ eig.shapes
    direct, formula, quad = np.zeros(N), np.zeros(N), np.zeros(N)
    for bm in s.beams:
        if bm.name not in links:
            continue
        ln, o, nb = links[bm.name], a.layout.beam_offset[bm.name], 6 * bm.nodes.shape[0]
        R = np.eye(3) if bm.axes is None else bm.axes
        u = np.einsum("ij,kjn->kin", R, raw[o : o + nb].reshape(-1, 3, N)).reshape(nb, N)
        shape = ln.T @ np.vstack([u, raw[o + nb : o + ln.T.shape[1]]])  # on the link's mesh
        res = (ln.K @ shape - (ln.M @ shape) * theta)[ln.interior]
        direct += np.einsum("in,in->n", res, sla.cho_solve(ln.factor, res)) / theta**2
        amp = ln.V @ raw[o + nb + k : o + ln.T.shape[1]]
        d = amp - u * theta
        q = (np.einsum("in,in->n", d, ln.E @ d) - 2 * theta * np.einsum("in,in->n", d, ln.E1 @ amp)
             + theta**2 * np.einsum("in,in->n", amp, ln.E2 @ amp)) / theta**2
        formula += q
        quad += q / (1.0 - theta / ln.cut)
    stated = np.maximum(_bound(theta, formula, quad), ROUNDOFF)
    dev = np.abs(eig.frequencies_hz / f_full - 1)
    return (f"residual by the formula within {np.max(np.abs(formula / direct - 1)):.1e} of the "
            f"direct one; bound {stated.max():.1e} >= deviation {dev.max():.1e}: "
            f"{'every mode' if np.all(stated >= dev) else 'NOT every mode'}")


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


def variant(red: Structure, meshed: dict[str, Beam], k: int, r: int
            ) -> tuple[Structure, dict[str, Link]]:
    """``red`` with every reduced link as :func:`reduced` makes it."""
    links: dict[str, Link] = {}
    beams = []
    for b in red.beams:
        if b.reduction is None:
            beams.append(b)
            continue
        nb, links[b.name] = reduced(meshed[b.name], b, k, r)
        beams.append(nb)
    return evolve(red, beams=tuple(beams)), links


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
                    s = variant(red, meshed, k, r)[0]
                    f, n, t = measure(s, plans)
                    dev = float(np.max(np.abs(f / f_full - 1)))
                    row.append(f"{'CB' if r == 0 else f'+X{r}'} {dev:.1e} ({n}, "
                               f"{t * 1e3:.2f} ms)")
                print(f"  k={k:2d}: " + "; ".join(row))
            k, r = BOUND[name]
            s, links = variant(red, meshed, k, r)
            print(f"  error bound of k={k} +X{r}: {residual_bound(s, links, k, f_full)}")


if __name__ == "__main__":
    main()
