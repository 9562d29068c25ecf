"""Beam elements against closed forms (/work/shared/reference/benchmarks.md, "Closed forms").

Euler-Bernoulli bending f = (beta L)^2 / (2 pi L^2) sqrt(EI / (rho A)); axial and torsion of
a fixed-free bar f = (2n-1)/(4L) sqrt(E/rho) (sqrt(G/rho)); cantilever with a tip mass:
1 + cos(bL) cosh(bL) + mu bL (cos(bL) sinh(bL) - sin(bL) cosh(bL)) = 0, mu = M_t/(rho A L).
Analyses use the core API (pinflex.core.structure / assembly / modal), no Pinocchio.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import direction_energy, straight_beam
from scipy.optimize import brentq

from pinflex.core.assembly import assemble
from pinflex.core.elements import beam as B  # noqa: N812
from pinflex.core.sections import Material, circle, explicit, rectangle
from pinflex.core.solvers.modal import solve

STEEL = Material.make(E=2.1e11, rho=7800.0, nu=0.3)
RECT = rectangle(0.04, 0.02)  # width along local y (=world y), height along z
L = 2.0
CANTILEVER_BL = (1.875104, 4.694091, 7.854757, 10.995541)
CLAMPED_BL = (4.730041, 7.853205, 10.995608)


def euler_f(bl: float, EI: float, rhoA: float, length: float = L) -> float:
    return bl**2 / (2 * math.pi * length**2) * math.sqrt(EI / rhoA)


def modes_by_direction(s, n_modes: int, direction: int, threshold: float = 0.9):
    a = assemble(s)
    e = solve(a.K, a.M, n_modes, a.mechanisms)
    frac = direction_energy(a, e.shapes)
    return e.frequencies_hz[frac[:, direction] > threshold]


def test_cantilever_bending_first_four():
    s = straight_beam(RECT, STEEL, L, 40)
    f = modes_by_direction(s, 16, 1)[:4]  # in-plane (x-y) bending: energy in uy, uses Iz
    ref = [euler_f(bl, STEEL.E * RECT.Iz, STEEL.rho * RECT.A) for bl in CANTILEVER_BL]
    np.testing.assert_allclose(f, ref, rtol=2e-4)


def test_clamped_clamped_bending_through_a_closure():
    s = straight_beam(RECT, STEEL, L, 40, support="clamped-clamped")
    f = modes_by_direction(s, 16, 2)[:3]  # out-of-plane (x-z) bending: uses Iy
    ref = [euler_f(bl, STEEL.E * RECT.Iy, STEEL.rho * RECT.A) for bl in CLAMPED_BL]
    np.testing.assert_allclose(f, ref, rtol=2e-4)


def test_free_free_bending_and_six_rigid_body_mechanisms():
    s = straight_beam(RECT, STEEL, L, 40, support="free-free")
    a = assemble(s)
    e = solve(a.K, a.M, 12, a.mechanisms)
    assert e.n_mechanisms == 6
    frac = direction_energy(a, e.shapes)
    f = e.frequencies_hz[frac[:, 1] > 0.9][:3]
    ref = [euler_f(bl, STEEL.E * RECT.Iz, STEEL.rho * RECT.A) for bl in CLAMPED_BL]
    np.testing.assert_allclose(f, ref, rtol=2e-4)


def test_axial_and_torsion_fixed_free():
    sec = circle(0.02)
    s = straight_beam(sec, STEEL, L, 40)
    fa = modes_by_direction(s, 40, 0)[:2]
    ft = modes_by_direction(s, 40, 3)[:2]
    # linear axial/torsion shape functions with consistent mass: error ~ (k h)^2 / 24,
    # (pi/2 / 40)^2 / 24 = 6.4e-5 (mode 1) and 5.8e-4 (mode 2) with 40 elements
    for k, (a, t) in enumerate(zip(fa, ft, strict=True), start=1):
        tol = 1e-4 * (2 * k - 1) ** 2
        assert a == pytest.approx((2 * k - 1) / (4 * L) * math.sqrt(STEEL.E / STEEL.rho), rel=tol)
        assert t == pytest.approx((2 * k - 1) / (4 * L) * math.sqrt(STEEL.G / STEEL.rho), rel=tol)


@pytest.mark.parametrize("mu", [0.2, 1.0, 5.0])
def test_cantilever_with_tip_mass(mu):
    rhoAL = STEEL.rho * RECT.A * L
    s = straight_beam(RECT, STEEL, L, 20, tip_mass=mu * rhoAL)
    f1 = modes_by_direction(s, 8, 1)[0]

    def g(x):
        return (1 + math.cos(x) * math.cosh(x)
                + mu * x * (math.cos(x) * math.sinh(x) - math.sin(x) * math.cosh(x)))

    bl = brentq(g, 0.3, 1.875104)  # first root lies below the bare cantilever's
    ref = euler_f(bl, STEEL.E * RECT.Iz, STEEL.rho * RECT.A)
    assert f1 == pytest.approx(ref, rel=1e-4)


def test_convergence_under_refinement_is_fourth_order():
    # exact roots of 1 + cos(x) cosh(x) = 0 (the tabulated 7 digits limit the error to 4e-8)
    bls = [brentq(lambda x: 1 + math.cos(x) * math.cosh(x), b - 0.01, b + 0.01)
           for b in CANTILEVER_BL[:2]]
    ref = [euler_f(bl, STEEL.E * RECT.Iz, STEEL.rho * RECT.A) for bl in bls]
    errs = []
    for n in (2, 4, 8, 16):
        f = modes_by_direction(straight_beam(RECT, STEEL, L, n), 12, 1)[:2]
        errs.append(np.abs(f / ref - 1))
    errs = np.array(errs)  # (4 meshes, 2 modes)
    assert np.all(np.diff(errs, axis=0) < 0), errs  # error decreases with the mesh
    order = np.log2(errs[:-1] / errs[1:])  # observed order per halving of h
    # consistent cubic Hermite elements: O(h^4)
    assert np.all(order[1:] > 3.7) and np.all(order[1:] < 4.3), (order, errs)


def _props(n=1, L_=0.7, theory_shear=None):
    sec = explicit(3e-3, 2e-6, 5e-6, 4e-6, ky=theory_shear, kz=theory_shear)
    ky = sec.ky if sec.ky is not None else 5 / 6
    kz = sec.kz if sec.kz is not None else 5 / 6
    f = lambda v: np.full(n, float(v))  # noqa: E731
    return B.ElementProps(f(L_), f(sec.A), f(sec.Iy), f(sec.Iz), f(sec.J), f(STEEL.E),
                          f(STEEL.G), f(STEEL.rho), f(ky), f(kz))


def _rotated(local):
    rng = np.random.default_rng(3)
    x1 = np.zeros((1, 3))
    x2 = rng.normal(size=(1, 3))
    x2 *= 0.7 / np.linalg.norm(x2)
    R = B.local_axes(x1, x2, rng.normal(size=(1, 3)))
    return B.to_world(local, R), x2[0]


@pytest.mark.parametrize("theory", ["euler", "timoshenko"])
@pytest.mark.parametrize("lumped", [False, True])
def test_element_matrices_symmetric_psd_six_rigid_modes(theory, lumped):
    p = _props()
    K, d = _rotated(B.local_stiffness(p, theory))
    M, _ = _rotated(B.local_mass(p, theory, lumped=lumped))
    K, M = K[0], M[0]
    np.testing.assert_allclose(K, K.T, atol=1e-9 * abs(K).max())
    np.testing.assert_allclose(M, M.T, atol=1e-12 * abs(M).max())
    wk = np.linalg.eigvalsh(K)
    assert wk.min() > -1e-9 * wk.max()
    assert np.sum(wk < 1e-9 * wk.max()) == 6  # exactly the six rigid-body motions
    assert np.linalg.eigvalsh(M).min() > 0.0  # positive definite
    # the six rigid-body motions of a free element are in the null space of K
    from pinflex.core.joints import rigid_offset

    G = np.vstack([np.eye(6), rigid_offset(d)])
    assert np.abs(K @ G).max() < 1e-9 * abs(K).max()


def test_timoshenko_tends_to_euler_as_shear_stiffness_grows():
    Ke = B.local_stiffness(_props(), "euler")[0]
    prev = np.inf
    for k in (1.0, 1e3, 1e6, 1e9):
        Kt = B.local_stiffness(_props(theory_shear=k), "timoshenko")[0]
        err = abs(Kt - Ke).max() / abs(Ke).max()
        assert err < prev
        prev = err
    assert prev < 1e-8
    # softer in shear: the Timoshenko element is never stiffer than the Euler one
    Kt = B.local_stiffness(_props(theory_shear=5 / 6), "timoshenko")[0]
    assert np.linalg.eigvalsh(Ke - Kt).min() > -1e-6 * abs(Ke).max()


def test_lumped_mass_total_and_consistent_total():
    p = _props(n=3)
    rhoAL = float(p.rho[0] * p.A[0] * p.L[0])
    for lumped in (True, False):
        Mw, _ = _rotated(B.local_mass(p, "euler", lumped=lumped)[:1])
        # a rigid translation along any world axis carries the element's whole mass
        for ax in range(3):
            u = np.zeros(12)
            u[ax] = u[6 + ax] = 1.0
            assert u @ Mw[0] @ u == pytest.approx(rhoAL, rel=1e-12)
    Ml = B.local_mass(p, "euler", lumped=True)
    assert np.count_nonzero(Ml[0] - np.diag(np.diag(Ml[0]))) == 0  # diagonal
    trans = np.diag(Ml[0])[[0, 1, 2, 6, 7, 8]]
    assert trans.sum() == pytest.approx(3 * rhoAL, rel=1e-12)


def test_lumped_mass_converges_to_the_same_frequencies():
    ref = euler_f(CANTILEVER_BL[0], STEEL.E * RECT.Iz, STEEL.rho * RECT.A)
    f = modes_by_direction(straight_beam(RECT, STEEL, L, 40, mass_model="lumped"), 8, 1)[0]
    assert f == pytest.approx(ref, rel=1e-3)
