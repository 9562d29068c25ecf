"""Tests of pinflex.core.elements.continuous: exact dynamic stiffness, Wittrick-Williams.

Closed forms and the SDLL01 values are those of /work/shared/reference/benchmarks.md
(Euler-Bernoulli, axial and torsion closed forms; VPCS SDLL01 case 1, code_aster sdll01a).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import pinflex.core.elements.clamped_counts as clamped_counts
import pinflex.core.elements.continuous as cont
from pinflex.core.elements.clamped_counts import clamped_clamped_count, clamped_clamped_counts
from pinflex.core.elements.continuous import dynamic_stiffness
from pinflex.core.solvers.ww_count import mode_shape, negative_eigenvalue_count, wittrick_williams
from pinflex.errors import AnalysisError, ModelError

# A stocky steel member with distinct Iy, Iz so that bending in both planes, axial and torsion
# modes interleave below 3 kHz.
PROPS = dict(A=1e-3, Iy=2e-7, Iz=5e-7, J=3e-7, E=2.1e11, G=8e10, rho=7800.0)


def static_frame(L, A, Iy, Iz, J, E, G, phi_y=0.0, phi_z=0.0):
    """Static 12x12 frame element (Przemieniecki), Timoshenko when phi != 0.

    phi_y = 12 E Iz / (ky G A L^2) for bending in x-y, phi_z = 12 E Iy / (kz G A L^2) for x-z.
    """
    k = np.zeros((12, 12))
    k[np.ix_([0, 6], [0, 6])] = E * A / L * np.array([[1, -1], [-1, 1]])
    k[np.ix_([3, 9], [3, 9])] = G * J / L * np.array([[1, -1], [-1, 1]])

    def bend(EI, phi, s):
        c = EI / (L**3 * (1 + phi))
        return c * np.array(
            [
                [12, s * 6 * L, -12, s * 6 * L],
                [s * 6 * L, (4 + phi) * L**2, -s * 6 * L, (2 - phi) * L**2],
                [-12, -s * 6 * L, 12, -s * 6 * L],
                [s * 6 * L, (2 - phi) * L**2, -s * 6 * L, (4 + phi) * L**2],
            ]
        )

    k[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = bend(E * Iz, phi_y, 1.0)
    k[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = bend(E * Iy, phi_z, -1.0)
    return k


def relmax(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ----------------------------------------------------------------------- member matrices


def test_static_limit_euler():
    L = 0.8
    k0 = static_frame(L, **{k: v for k, v in PROPS.items() if k != "rho"})
    assert relmax(dynamic_stiffness(0.0, L, **PROPS), k0) < 1e-14
    # a tiny frequency: the series branch has no cancellation
    assert relmax(dynamic_stiffness(1e-3, L, **PROPS), k0) < 1e-12


def test_static_limit_timoshenko():
    L, ky, kz = 0.3, 0.85, 0.7
    p = {k: v for k, v in PROPS.items() if k != "rho"}
    phi_y = 12 * p["E"] * p["Iz"] / (ky * p["G"] * p["A"] * L**2)
    phi_z = 12 * p["E"] * p["Iy"] / (kz * p["G"] * p["A"] * L**2)
    k0 = static_frame(L, **p, phi_y=phi_y, phi_z=phi_z)
    kd = dynamic_stiffness(0.0, L, **PROPS, ky=ky, kz=kz, timoshenko=True)
    assert relmax(kd, k0) < 1e-12
    kd = dynamic_stiffness(1e-2, L, **PROPS, ky=ky, kz=kz, timoshenko=True)
    assert relmax(kd, k0) < 1e-10


@pytest.mark.parametrize("omega", [0.0, 1.0, 5.0, 20.0])
def test_symmetric_and_timoshenko_tends_to_euler(omega):
    # a very slender member: shear and rotary inertia are negligible
    L = 40.0
    ke = dynamic_stiffness(omega, L, **PROPS)
    kt = dynamic_stiffness(omega, L, **PROPS, ky=1e6, kz=1e6, timoshenko=True)
    assert np.array_equal(ke, ke.T)
    assert np.array_equal(kt, kt.T)
    assert relmax(kt, ke) < 1e-4


def test_timoshenko_branches_agree(monkeypatch):
    # the matrix-exponential and the exponential-basis evaluations overlap
    for b2 in (20.0, 200.0, 2000.0):
        k_basis = cont._timoshenko_nondimensional(b2, 1e-3, 3e-3)
        monkeypatch.setattr(cont, "_EXPM_LIMIT", 1e9)
        k_expm = cont._timoshenko_nondimensional(b2, 1e-3, 3e-3)
        monkeypatch.setattr(cont, "_EXPM_LIMIT", 0.5)
        assert relmax(k_basis, k_expm) < 1e-11


def test_euler_series_and_hyperbolic_branches_agree(monkeypatch):
    L, EI, rhoA = 1.0, 2e4, 3.0
    omega = (0.999**2) * math.sqrt(EI / rhoA)  # beta L = 0.999
    k_series = cont._euler_bending(omega, L, EI, rhoA)
    monkeypatch.setattr(cont, "_SERIES_LIMIT", 0.5)
    k_hyp = cont._euler_bending(omega, L, EI, rhoA)
    assert relmax(k_series, k_hyp) < 1e-12


def test_high_frequency_no_overflow():
    k = dynamic_stiffness(1e7, 2.0, **PROPS)
    assert np.all(np.isfinite(k))


def test_invalid_inputs():
    with pytest.raises(ModelError, match="L = -1"):
        dynamic_stiffness(1.0, -1.0, **PROPS)
    with pytest.raises(ModelError, match="omega"):
        dynamic_stiffness(-1.0, 1.0, **PROPS)
    with pytest.raises(ModelError, match="ky and kz"):
        dynamic_stiffness(1.0, 1.0, **PROPS, timoshenko=True)
    with pytest.raises(ModelError, match="unknown component"):
        clamped_clamped_count(1.0, 1.0, **PROPS, components=("bending",))


# ----------------------------------------------------------------------- counts


def test_negative_eigenvalue_count_with_2x2_pivots():
    rng = np.random.default_rng(1)
    assert negative_eigenvalue_count(np.array([[0.0, 1.0], [1.0, 0.0]])) == 1
    assert negative_eigenvalue_count(np.array([[-1.0, 3.0], [3.0, -1.0]])) == 1
    assert negative_eigenvalue_count(-np.eye(3)) == 3
    for n in (1, 5, 12, 30):
        for _ in range(20):
            a = rng.standard_normal((n, n))
            a = a + a.T
            a[rng.random(n) < 0.3, :] *= 0.0
            a = 0.5 * (a + a.T) + np.diag(rng.standard_normal(n)) * 1e-3
            assert negative_eigenvalue_count(a) == int(np.sum(np.linalg.eigvalsh(a) < 0))


def test_euler_bending_count_matches_clamped_clamped_roots():
    L, EI, rhoA = 1.0, 1.0, 1.0
    roots = [brentq(lambda x: 1 - math.cosh(x) * math.cos(x), a, a + 1)
             for a in (4.2, 7.3, 10.5, 13.6, 16.8)]
    for x in np.linspace(0.1, 18.0, 400):
        omega = x**2 * math.sqrt(EI / rhoA) / L**2
        expected = sum(r < x for r in roots)
        assert clamped_counts._euler_bending_count(omega, L, EI, rhoA) == expected


def test_timoshenko_count_slender_limit_equals_euler():
    L = 20.0
    p = dict(PROPS)
    roots = [4.730041, 7.853205, 10.995608, 14.137165, 17.278760, 20.420352]
    mids = [0.5 * (a + b) for a, b in zip([0.0] + roots[:-1], roots, strict=True)]
    for x in mids:
        omega = x**2 * math.sqrt(p["E"] * p["Iz"] / (p["rho"] * p["A"])) / L**2
        ce = clamped_clamped_counts(omega, L, **p)
        ct = clamped_clamped_counts(omega, L, **p, ky=1.0, kz=1.0, timoshenko=True)
        assert ce.bending_xy == ct.bending_xy
        assert ce.bending_xz == ct.bending_xz


def test_rod_counts():
    L, E, rho = 2.0, 2.1e11, 7800.0
    c = math.sqrt(E / rho)
    for n in range(4):
        w = (n + 0.5) * math.pi * c / L
        assert clamped_clamped_counts(w, L, **PROPS).axial == n
    assert clamped_clamped_counts(math.pi * c / L, L, **PROPS).axial == 0  # strictly below


# ----------------------------------------------------------------------- small structures


def assemble(omega, lengths, fixed, props, dofs=tuple(range(6)), timoshenko=False, k=None):
    """Dynamic stiffness of members in series along x, keeping local DOFs ``dofs`` per node.

    fixed: set of (node, local dof) removed (clamped).
    """
    n_nodes = len(lengths) + 1
    free = [(n, d) for n in range(n_nodes) for d in dofs if (n, d) not in fixed]
    index = {nd: i for i, nd in enumerate(free)}
    kk = np.zeros((len(free), len(free)))
    extra = dict(ky=k, kz=k, timoshenko=True) if timoshenko else {}
    for e, L in enumerate(lengths):
        ke = dynamic_stiffness(omega, L, **props, **extra)
        glob = [(e + i // 6, i % 6) for i in range(12)]
        sel = [i for i, nd in enumerate(glob) if nd in index]
        idx = [index[glob[i]] for i in sel]
        kk[np.ix_(idx, idx)] += ke[np.ix_(sel, sel)]
    return kk


def j0(omega, lengths, props, components=cont.COMPONENTS, timoshenko=False, k=None):
    extra = dict(ky=k, kz=k, timoshenko=True) if timoshenko else {}
    return sum(
        clamped_clamped_count(omega, L, **props, **extra, components=components)
        for L in lengths
    )


def bending_roots(equation, n):
    """First n roots beta*L of equation(x) = 0, one per interval of width pi."""
    out, a = [], 1.0
    while len(out) < n:
        b = a + 0.05
        if equation(a) * equation(b) < 0:
            out.append(brentq(equation, a, b, xtol=1e-14))
        a = b
    return out


def euler_freqs(beta_l, L, E, I, rho, A):
    return [x**2 / (2 * math.pi * L**2) * math.sqrt(E * I / (rho * A)) for x in beta_l]


def test_cantilever_beta_l_table():
    # benchmarks.md, closed forms: cantilever 1.875104, 4.694091, 7.854757, 10.995541
    roots = bending_roots(lambda x: 1 + math.cos(x) * math.cosh(x), 4)
    assert np.allclose(roots, [1.875104, 4.694091, 7.854757, 10.995541], atol=1e-6)
    roots = bending_roots(lambda x: 1 - math.cos(x) * math.cosh(x), 3)
    assert np.allclose(roots, [4.730041, 7.853205, 10.995608], atol=1e-6)


def analytic_3d(L, p, bending_equation, rod_mode, fmax=3000.0):
    """Merged analytic frequencies [Hz] below fmax of a straight member, both planes."""
    out = []
    for inertia in (p["Iy"], p["Iz"]):
        out += euler_freqs(bending_roots(bending_equation, 10), L, p["E"], inertia, p["rho"],
                           p["A"])
    c_ax = math.sqrt(p["E"] / p["rho"])
    c_to = math.sqrt(p["G"] * p["J"] / (p["rho"] * (p["Iy"] + p["Iz"])))
    for c in (c_ax, c_to):
        out += [rod_mode(n) * c / L for n in range(1, 20)]
    return np.sort([f for f in out if f < fmax]), 2 * math.pi * fmax


@pytest.mark.parametrize("n_members", [1, 3])
def test_cantilever_3d_all_components(n_members):
    L = 1.0
    p = PROPS
    ref, wmax = analytic_3d(L, p, lambda x: 1 + math.cos(x) * math.cosh(x),
                            lambda n: (2 * n - 1) / 4)
    lengths = [L / n_members] * n_members
    fixed = {(0, d) for d in range(6)}
    f = wittrick_williams(lambda w: assemble(w, lengths, fixed, p), lambda w: j0(w, lengths, p),
                          omega_max=wmax, tol=1e-11)
    assert len(f) == len(ref)
    assert np.max(np.abs(f - ref) / ref) < 1e-9


@pytest.mark.parametrize("lengths", [[0.5, 0.5], [0.4, 0.6]])
def test_clamped_clamped_interior_node_at_member_frequency(lengths):
    # Fixed-fixed torsion (and axial) modes n = 2 (equal halves) or n = 5 (0.4/0.6) leave the
    # interior node still: the structure frequency equals the members' clamped-clamped
    # frequencies and is seen only through J0. No mode may be missed or duplicated.
    L = sum(lengths)
    p = PROPS
    ref, wmax = analytic_3d(L, p, lambda x: 1 - math.cos(x) * math.cosh(x), lambda n: n / 2,
                            fmax=5500.0)
    fixed = {(0, d) for d in range(6)} | {(len(lengths), d) for d in range(6)}
    f = wittrick_williams(lambda w: assemble(w, lengths, fixed, p), lambda w: j0(w, lengths, p),
                          omega_max=wmax, tol=1e-11)
    assert len(f) == len(ref)
    assert np.max(np.abs(f - ref) / ref) < 1e-9
    # the count just below and above a coincident frequency
    n = 2 if lengths[0] == 0.5 else 5
    c_torsion = math.sqrt(p["G"] * p["J"] / (p["rho"] * (p["Iy"] + p["Iz"])))
    w_c = 2 * math.pi * n / 2 * c_torsion / L
    assert w_c < wmax
    for factor in (1 - 1e-9, 1 + 1e-9):
        w = w_c * factor
        count = j0(w, lengths, p) + negative_eigenvalue_count(assemble(w, lengths, fixed, p))
        assert count == int(np.sum(2 * math.pi * ref < w))


# SDLL01 case 1 (benchmarks.md): Timoshenko, simply supported, in-plane.
SDLL01 = dict(A=0.02, Iy=1.6667e-5, Iz=6.6667e-5, J=4.5776e-5, E=2e11, G=2e11 / 2.6,
              rho=7800.0)
SDLL01_K = 1 / 1.17692
SDLL01_REF = [431.555, 1265.924, 1498.295, 2870.661, 3797.773, 4377.837]


def timoshenko_ss_closed_form(p, k, L, n):
    alpha = n * math.pi / L
    rho, E, G, A, I = p["rho"], p["E"], p["G"], p["A"], p["Iz"]
    a = rho**2 * I / (k * G)
    b = rho * A + rho * I * alpha**2 + E * I * alpha**2 * rho / (k * G)
    c = E * I * alpha**4
    w2 = (b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(w2) / (2 * math.pi)


@pytest.mark.parametrize("n_members", [1, 3])
def test_sdll01_timoshenko_simply_supported(n_members):
    p, k, L = SDLL01, SDLL01_K, 1.0
    lengths = [L / n_members] * n_members
    in_plane = (0, 1, 5)
    fixed = {(0, 0), (0, 1), (n_members, 1)}
    comps = ("axial", "bending_xy")
    f = wittrick_williams(
        lambda w: assemble(w, lengths, fixed, p, dofs=in_plane, timoshenko=True, k=k),
        lambda w: j0(w, lengths, p, components=comps, timoshenko=True, k=k),
        n_modes=6, tol=1e-11, omega_start=100.0,
    )
    closed = sorted([timoshenko_ss_closed_form(p, k, L, n) for n in (1, 2, 3)]
                    + [(2 * n - 1) / (4 * L) * math.sqrt(p["E"] / p["rho"]) for n in (1, 2)])
    closed = sorted(closed + [timoshenko_ss_closed_form(p, k, L, 4)])[:6]
    assert np.max(np.abs(f - closed) / closed) < 1e-9
    # The listed "analytical" values are reproduced exactly for the axial modes (2e-7) but
    # deviate from the benchmark's own Timoshenko frequency equation (matched above to 1e-9)
    # by +0.076 %, +0.139 %, +0.005 %, -0.379 % on bending modes 1-4: they rest on a model
    # detail the sheet does not give. Checked to 0.4 %.
    err = np.abs(f - SDLL01_REF) / SDLL01_REF
    assert err[[1, 4]].max() < 1e-6
    assert err.max() < 4e-3
    # Euler would give 459.2 Hz: the theory matters
    assert abs(f[0] - 459.2) > 20


def test_timoshenko_clamped_member_counts_consistent():
    # The clamped-clamped frequencies of one Timoshenko member (J0 alone, no nodal DOFs)
    # equal those of the same beam split in two with a free interior node; ten modes reach
    # past the shear cut-off (7.98 kHz) into the second spectrum.
    p, k, L = SDLL01, SDLL01_K, 1.0
    comps = ("bending_xy",)

    def single(w):
        return clamped_clamped_count(w, L, **p, ky=k, kz=k, timoshenko=True, components=comps)

    f1 = wittrick_williams(lambda w: np.zeros((0, 0)), single, n_modes=10, tol=1e-11,
                           omega_start=100.0)
    lengths = [0.35, 0.65]
    fixed = {(0, d) for d in (1, 5)} | {(2, d) for d in (1, 5)}
    f2 = wittrick_williams(
        lambda w: assemble(w, lengths, fixed, p, dofs=(1, 5), timoshenko=True, k=k),
        lambda w: j0(w, lengths, p, components=comps, timoshenko=True, k=k),
        n_modes=10, tol=1e-11, omega_start=100.0,
    )
    assert np.max(np.abs(f1 - f2) / f2) < 1e-9
    # shear and rotary inertia lower the Euler clamped-clamped frequency
    fe = euler_freqs([4.730041], L, p["E"], p["Iz"], p["rho"], p["A"])[0]
    assert f1[0] < fe


def test_mode_shape_cantilever_first_mode():
    L, p = 1.0, PROPS
    fixed = {(0, d) for d in range(6)}
    f = wittrick_williams(lambda w: assemble(w, [L], fixed, p), lambda w: j0(w, [L], p),
                          n_modes=1, tol=1e-13)
    v = mode_shape(assemble(2 * math.pi * f[0], [L], fixed, p))
    # the first mode bends in the x-z plane (Iy < Iz): tip uz and ry only, ry = -duz/dx
    assert abs(v[2]) > 0.1 and v[4] * v[2] < 0
    assert np.all(np.abs(v[[0, 1, 3, 5]]) < 1e-6)
    # tip slope / deflection ratio of the first cantilever mode
    x = 1.875104068711961
    sigma = (math.sinh(x) - math.sin(x)) / (math.cosh(x) + math.cos(x))
    deflection = (math.cosh(x) - math.cos(x)) - sigma * (math.sinh(x) - math.sin(x))
    slope = x / L * ((math.sinh(x) + math.sin(x)) - sigma * (math.cosh(x) - math.cos(x)))
    assert -v[4] / v[2] == pytest.approx(slope / deflection, rel=1e-6)


def test_free_free_rigid_body_modes():
    # 6 zero-frequency modes stop at the floor; then bending in x-z (Iy) and x-y (Iz)
    L, p = 1.0, PROPS
    f = wittrick_williams(lambda w: assemble(w, [L], set(), p), lambda w: j0(w, [L], p),
                          n_modes=8, tol=1e-12)
    assert np.all(f[:6] < 1e-3)
    x = bending_roots(lambda t: 1 - math.cos(t) * math.cosh(t), 1)
    ref = [euler_freqs(x, L, p["E"], i, p["rho"], p["A"])[0] for i in (p["Iy"], p["Iz"])]
    assert np.allclose(f[6:], ref, rtol=1e-8)


def test_wittrick_williams_argument_errors():
    with pytest.raises(AnalysisError, match="exactly one"):
        wittrick_williams(lambda w: np.eye(1), lambda w: 0)
    with pytest.raises(AnalysisError, match="exactly one"):
        wittrick_williams(lambda w: np.eye(1), lambda w: 0, n_modes=1, omega_max=1.0)

