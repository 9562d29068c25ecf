"""Modal analysis with continuous (exact dynamic stiffness) beam members.

A ``beam = "continuous"`` link is one member per segment between its attachment points,
whose stiffness is the exact, frequency-dependent dynamic stiffness of a uniform 3-D beam
(:mod:`pinflex.core.elements.continuous`).
The joint and closure transformation ``T`` does not depend on
the frequency, so the structure's dynamic stiffness is ``D(w) = T^T D_raw(w) T`` where the
other links contribute ``K - w^2 M``. Natural frequencies are found by the
Wittrick-Williams count ``J(w) = J0(w) + s{D(w)}`` (members' clamped-clamped counts plus
negative eigenvalues) and bisection: no mode is missed or duplicated, also near a
member's clamped-clamped frequencies. Mode shapes are null vectors of ``D(w_k)``,
normalised with the exact modal mass ``-dD/d(w^2)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly import Assembly, beam_axes, dense, rotate_block
from pinflex.core.elements.beam import assemble_chain
from pinflex.core.elements.clamped_counts import clamped_clamped_count
from pinflex.core.elements.continuous import dynamic_stiffness
from pinflex.core.solvers.modal import Eigen, _split_massless
from pinflex.core.solvers.ww_count import mode_shape, wittrick_williams
from pinflex.core.structure import Beam
from pinflex.errors import AnalysisError

FloatArray = NDArray[np.float64]


def _member_props(b: Beam) -> list[dict[str, Any]]:
    sec, mat = b.section, b.material
    ky, kz = sec.shear_factors(mat.nu)
    L = np.linalg.norm(np.diff(b.nodes, axis=0), axis=1)
    return [dict(L=float(li), A=sec.A, Iy=sec.Iy, Iz=sec.Iz, J=sec.J, E=mat.E, G=mat.G,
                 rho=mat.rho, ky=ky, kz=kz) for li in L]


def link_dynamic_stiffness(b: Beam, omega: float) -> FloatArray:
    """(6 m, 6 m) exact dynamic stiffness of a continuous link in world axes."""
    tim = b.theory == "timoshenko"
    members = np.array([dynamic_stiffness(omega, timoshenko=tim, **p) for p in _member_props(b)])
    return rotate_block(assemble_chain(members), beam_axes(b), b.nodes.shape[0])


class DynamicModel:
    """The dynamic stiffness ``D(w)`` of an assembly with continuous links."""

    def __init__(self, a: Assembly) -> None:
        self.a = a
        self.cont = [b for b in a.structure.beams if b.kind == "continuous"]
        T = dense(a.T)
        lay = a.layout
        self.T_link = {b.name: T[lay.beam_offset[b.name] : lay.beam_offset[b.name] + b.size]
                       for b in self.cont}
        K = dense(a.K).copy()
        M = dense(a.M).copy()
        # The continuous links' static/consistent part is removed; D_l(w) is added back.
        for b in self.cont:
            Tl = self.T_link[b.name]
            bm = a.beam_mats[b.name]
            K -= Tl.T @ bm.K @ Tl
            M -= Tl.T @ bm.M @ Tl
        self.K0, self.M0 = K, M
        self.props = {b.name: _member_props(b) for b in self.cont}
        # A rigid motion's exact inertia is the consistent mass's, so each zero-stiffness
        # motion adds exactly one negative eigenvalue to D(w) at every w > 0.
        self.r = a.mechanisms.shape[1]
        if self.r and _split_massless(dense(a.M), a.mechanisms)[1].shape[1]:
            raise AnalysisError(
                "a part with no mass can move freely (a mass-less mechanism): give it mass "
                "or lock the joint"
            )

    def full(self, omega: float) -> FloatArray:
        """(n, n) dynamic stiffness in the generalised coordinates at ``omega`` [rad/s]."""
        D = self.K0 - omega**2 * self.M0
        for b in self.cont:
            Tl = self.T_link[b.name]
            D += Tl.T @ link_dynamic_stiffness(b, omega) @ Tl
        return 0.5 * (D + D.T)

    def __call__(self, omega: float) -> FloatArray:
        """Dynamic stiffness at ``omega`` [rad/s]."""
        return self.full(omega)

    def j0(self, omega: float) -> int:
        """Sum of the members' clamped-clamped counts below ``omega``, less the mechanisms."""
        n = -self.r if omega > 0 else 0
        for b in self.cont:
            tim = b.theory == "timoshenko"
            for p in self.props[b.name]:
                n += clamped_clamped_count(omega, timoshenko=tim, **p)
        return n

    def modal_mass(self, omega: float, h: float = 1e-4) -> FloatArray:
        """``-dD/d(w^2)`` (n, n) by central differences (the exact kinetic-energy form)."""
        w2 = omega**2
        d = max(h * w2, 1e-6)
        hi = self.full(float(np.sqrt(w2 + d)))
        lo = self.full(float(np.sqrt(max(w2 - d, 0.0))))
        return -(hi - lo) / (2 * d) if w2 > d else -(hi - self.full(omega)) / d


def solve_continuous(a: Assembly, n: int, tol: float = 1e-10) -> Eigen:
    """Lowest ``n`` elastic modes of an assembly with continuous links (Wittrick-Williams).

    Raises:
        AnalysisError: no frequency bracket found.
    """
    dm = DynamicModel(a)
    est = _estimate(a)
    freqs = wittrick_williams(dm, dm.j0, n_modes=n, tol=tol, omega_start=max(est, 1e-3))
    w = 2 * np.pi * np.asarray(freqs)
    shapes = []
    for wk in w:
        v = mode_shape(dm(float(wk)))
        Mk = dm.modal_mass(float(wk))
        mk = float(v @ Mk @ v)
        if mk <= 0:
            raise AnalysisError(f"mode at {wk / 2 / np.pi:.6g} Hz has a non-positive modal mass")
        shapes.append(v / np.sqrt(mk))
    V = np.array(shapes).T if shapes else np.zeros((a.n, 0))
    return Eigen(w**2, V, a.mechanisms.shape[1])


def _estimate(a: Assembly) -> float:
    """A first trial frequency [rad/s]: the lowest one of the one-member FE model."""
    from pinflex.core.solvers.modal import solve

    try:
        e = solve(a.K, a.M, 1, a.mechanisms)
        return float(np.sqrt(max(e.omega2[0], 0.0)))
    except AnalysisError:
        return 1.0
