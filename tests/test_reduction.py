"""Tests of pinflex.core.reduction: Guyan, Craig-Bampton, writing super-elements, fine beams."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse

import pinflex.core.reduction as red
from pinflex.core.elements.superelement import rigid_body_modes
from pinflex.core.reduction import craig_bampton, fine_beam, guyan
from pinflex.errors import AnalysisError, InputFileError, ModelError
from pinflex.io.matrices import load_superelement, read_matrix, write_superelement

# Rectangular steel section 30 x 12 mm: distinct bending planes.
B, H = 0.030, 0.012
SEC = dict(A=B * H, Iy=B * H**3 / 12, Iz=H * B**3 / 12, J=0.263 * B * H**3, E=2.1e11,
           G=8.1e10, rho=7850.0)
# Solid circular steel link, r = 15 mm (Craig-Bampton convergence tests).
R = 0.015
CIRC = dict(A=np.pi * R**2, Iy=np.pi * R**4 / 4, Iz=np.pi * R**4 / 4, J=np.pi * R**4 / 2,
            E=2.1e11, G=8.1e10, rho=7850.0)
L = 0.8
N_EL = 20


def beam(n=N_EL, p2=(L, 0.0, 0.0), sec=SEC):
    return fine_beam([0.0, 0.0, 0.0], p2, **sec, n_elements=n)


def ends(n=N_EL):
    return np.r_[0:6, 6 * n : 6 * n + 6]


def eig(k, m):
    return scipy.linalg.eigh(k, m, eigvals_only=True)


def freqs(k, m):
    return np.sqrt(np.clip(eig(k, m), 0.0, None)) / (2 * np.pi)


def test_guyan_is_exact_static_stiffness():
    # Static condensation of an Euler beam onto its ends is exact: the 12x12 element of L.
    k, m, _ = beam()
    kr, _, t = guyan(k, m, ends())
    # one element along x: local axes are the world axes, so the element's local matrix
    k1, _, _ = fine_beam([0, 0, 0], [L, 0, 0], n_elements=1, **SEC)
    assert np.max(np.abs(kr - k1)) < 1e-8 * np.max(np.abs(k1))
    assert np.array_equal(t[ends()], np.eye(12))


def test_guyan_free_free_upper_bounds_and_rigid_modes():
    k, m, _ = beam()
    kr, mr, _ = guyan(k, m, ends())
    lam_full = eig(k, m)
    lam_red = eig(kr, mr)
    scale = lam_full[-1]
    assert np.all(np.abs(lam_red[:6]) < 1e-9 * scale)  # six rigid-body modes
    assert np.all(lam_red[6:] >= lam_full[6:12] * (1 - 1e-10))  # Rayleigh-Ritz bounds
    r = rigid_body_modes([0, 0, 0], [L, 0, 0])
    assert np.linalg.norm(kr @ r) <= 1e-9 * np.linalg.norm(kr) * np.linalg.norm(r)


def test_guyan_cantilever_upper_bounds():
    k, m, _ = beam()
    free = np.arange(6, k.shape[0])
    kc, mc = k[np.ix_(free, free)], m[np.ix_(free, free)]
    tip = np.arange(kc.shape[0] - 6, kc.shape[0])
    kr, mr, _ = guyan(kc, mc, tip)
    f_full, f_red = freqs(kc, mc)[:6], freqs(kr, mr)
    assert np.all(f_red >= f_full * (1 - 1e-10))
    # the Guyan tip model overestimates the first cantilever bending mode by about 1 %
    assert f_red[0] / f_full[0] - 1 < 0.02


def cb_errors(k, m, boundary, n_check, first_elastic):
    """Relative errors of the first n_check elastic frequencies for 2, 4, 8 modes."""
    f_full = freqs(k, m)[first_elastic : first_elastic + n_check]
    out = {}
    for n in (2, 4, 8):
        kr, mr, _ = craig_bampton(k, m, boundary, n)
        f = freqs(kr, mr)[first_elastic : first_elastic + n_check]
        out[n] = np.abs(f - f_full) / f_full
    return out


def test_craig_bampton_converges_free_free():
    # Measured max errors over the first 4 elastic modes: 2 modes 48.6 %, 4 modes 0.44 %,
    # 8 modes 0.091 %. (With the 30 x 12 mm rectangle the 8 fixed-interface modes spread over
    # two bending planes and torsion and the 8-mode error stays at 0.36 %.)
    k, m, _ = beam(sec=CIRC)
    err = cb_errors(k, m, ends(), 4, 6)
    e2, e4, e8 = (float(err[n].max()) for n in (2, 4, 8))
    assert e8 < e4 < e2
    assert e8 < 1e-3
    kr, _, _ = craig_bampton(k, m, ends(), 8)
    r = np.vstack([rigid_body_modes([0, 0, 0], [L, 0, 0]), np.zeros((8, 6))])
    assert np.linalg.norm(kr @ r) <= 1e-9 * np.linalg.norm(kr) * np.linalg.norm(r)


def test_craig_bampton_converges_clamped():
    # Measured: 2 modes 0.42 %, 4 modes 0.11 %, 8 modes 0.014 % (first 4 modes).
    k, m, _ = beam(sec=CIRC)
    free = np.arange(6, k.shape[0])
    kc, mc = k[np.ix_(free, free)], m[np.ix_(free, free)]
    tip = np.arange(kc.shape[0] - 6, kc.shape[0])
    err = cb_errors(kc, mc, tip, 4, 0)
    e2, e4, e8 = (float(err[n].max()) for n in (2, 4, 8))
    assert e8 < e4 < e2
    assert e8 < 1e-3


def test_craig_bampton_structure():
    k, m, _ = beam()
    kr, mr, t = craig_bampton(k, m, ends(), 5)
    # modal block of K is diag(omega^2) ascending, of M the identity; no K coupling
    w2 = np.diag(kr)[12:]
    assert np.allclose(kr[12:, 12:], np.diag(w2), atol=1e-9 * w2.max())
    assert np.all(np.diff(w2) > 0)
    assert np.allclose(mr[12:, 12:], np.eye(5), atol=1e-10)
    assert np.all(kr[:12, 12:] == 0.0)
    assert np.allclose(kr, t.T @ k @ t, atol=1e-8 * np.abs(kr).max())
    # zero modes = Guyan
    kg, mg, _ = guyan(k, m, ends())
    k0, m0, _ = craig_bampton(k, m, ends(), 0)
    assert np.allclose(k0, kg) and np.allclose(m0, mg)


def test_sparse_matches_dense(monkeypatch):
    k, m, _ = beam()
    ks, ms = scipy.sparse.csr_matrix(k), scipy.sparse.csr_matrix(m)
    kg, mg, _ = guyan(k, m, ends())
    kgs, mgs, _ = guyan(ks, ms, ends())
    assert np.allclose(kgs, kg, rtol=1e-10, atol=1e-10 * np.abs(kg).max())
    assert np.allclose(mgs, mg, rtol=1e-10, atol=1e-12)
    monkeypatch.setattr(red, "DENSE_MAX", 10)  # force eigsh shift-invert
    kc, mc, _ = craig_bampton(k, m, ends(), 6)
    kcs, mcs, _ = craig_bampton(ks, ms, ends(), 6)
    assert np.allclose(np.diag(kcs)[12:], np.diag(kc)[12:], rtol=1e-9)
    assert np.allclose(eig(kcs, mcs), eig(kc, mc), rtol=1e-8, atol=1e-6)


def test_reduction_errors():
    k, m, _ = beam(n=4)
    with pytest.raises(AnalysisError, match="guyan: interior stiffness is not positive"):
        guyan(k, m, [0, 1, 2])
    with pytest.raises(AnalysisError, match="craig_bampton: interior stiffness is singular"):
        craig_bampton(scipy.sparse.csc_matrix(k), scipy.sparse.csc_matrix(m), [0, 1, 2], 1)
    with pytest.raises(ModelError, match="boundary DOFs must be distinct"):
        guyan(k, m, [0, 0, 1])
    with pytest.raises(ModelError, match="n_modes = 99"):
        craig_bampton(k, m, ends(4), 99)


def test_write_superelement_formats(tmp_path):
    k, m, _ = beam()
    kr, mr, _ = craig_bampton(k, m, ends(), 3)  # 15 DOFs: 2 grids + 3 scalar points
    for suffix, tol in ((".npz", 0.0), (".mtx", 1e-15), (".pch", 1e-9)):
        spec = write_superelement(tmp_path / f"cb{suffix}", kr, mr)
        k2, m2 = load_superelement(spec, tmp_path)
        assert k2.shape == (15, 15)
        assert np.max(np.abs(k2 - kr)) <= tol * np.abs(kr).max()
        assert np.max(np.abs(m2 - mr)) <= tol * np.abs(mr).max()
    assert read_matrix(tmp_path / "cb.pch", name="KAAX").shape == (15, 15)
    with pytest.raises(InputFileError, match=r"cb\.txt: unknown super-element format"):
        write_superelement(tmp_path / "cb.txt", kr, mr)


def test_fine_beam_orientation_invariance_and_mass():
    k, m, nodes = beam(n=10)
    d = np.array([1.0, 2.0, -2.0]) / 3.0 * L
    k2, m2, nodes2 = fine_beam([0, 0, 0], d, **SEC, n_elements=10, z_ref=[0, 0, 1])
    assert np.allclose(nodes2[-1], d) and nodes.shape == (11, 3)
    assert np.allclose(eig(k2, m2), eig(k, m), rtol=1e-8, atol=1e-3)
    r = rigid_body_modes([0, 0, 0], d)
    # total mass from a rigid translation, using all nodes' rigid field
    rr = np.vstack([rigid_body_modes(p, p)[:6] for p in nodes2])
    mass = rr.T @ m2 @ rr
    assert mass[0, 0] == pytest.approx(SEC["rho"] * SEC["A"] * L, rel=1e-12)
    assert r.shape == (12, 6)
    # a taper of 1 is the uniform beam
    k3, m3, _ = fine_beam([0, 0, 0], [L, 0, 0], **SEC, n_elements=10, taper=(1.0, 1.0))
    assert np.allclose(k3, k) and np.allclose(m3, m)
    k4, m4, _ = fine_beam([0, 0, 0], [L, 0, 0], **SEC, n_elements=10, taper=(1.2, 0.8))
    assert not np.allclose(k4, k)
    with pytest.raises(ModelError, match="p1 and p2 coincide"):
        fine_beam([0, 0, 0], [0, 0, 0], **SEC, n_elements=2)
