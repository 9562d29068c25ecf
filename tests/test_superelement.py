"""Tests of pinflex.core.elements.superelement: matrix readers and super-element checks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
import scipy.sparse

from pinflex.core.elements.superelement import check_superelement, rigid_body_modes
from pinflex.core.reduction import fine_beam, guyan
from pinflex.errors import ConfigError, InputFileError, ModelError
from pinflex.io.matrices import load_superelement, read_matrix, write_superelement

DATA = Path(__file__).parent / "data" / "superelement"

A3 = np.array([[4.0, 1.0, 0.0], [0.0, 3.0, 2.5e-7], [-1.0, 0.0, 2.0]])
S4 = np.array(
    [[10.0, -2.0, 0.0, 1.5], [-2.0, 8.0, -3.0, 0.0], [0.0, -3.0, 6.0, 0.25], [1.5, 0.0, 0.25, 4.0]]
)


def dmig_expected():
    """The matrices of the three hand-written dmig_*.pch files (grid 10 = DOFs 0-5)."""
    k = np.zeros((12, 12))
    k[0, 0] = 2.0e6
    k[1, 1] = 3.5e5
    k[0, 6] = k[6, 0] = -2.0e6
    k[6, 6] = 2.0e6
    k[1, 11] = k[11, 1] = -1250.0
    k[11, 11] = 7.5
    m = np.zeros((12, 12))
    m[0, 0] = 1.0
    m[2, 8] = m[8, 2] = 0.25
    m[8, 8] = 0.5
    return k, m


# ----------------------------------------------------------------------- Harwell-Boeing


def test_rua_file_written_by_scipy():
    assert np.array_equal(read_matrix(DATA / "rua_3x3.rb"), A3)


def test_rua_roundtrip_scipy_hb_write(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.standard_normal((7, 7)) * (rng.random((7, 7)) < 0.5)
    a[np.arange(7), np.arange(7)] = rng.standard_normal(7)
    scipy.io.hb_write(tmp_path / "a.rb", scipy.sparse.csc_matrix(a))
    assert np.array_equal(read_matrix(tmp_path / "a.rb"), a)


def test_rsa_ansys_lower_triangle():
    assert np.array_equal(read_matrix(DATA / "rsa_4x4_ansys.rb"), S4)


def test_rsa_d_exponents_scale_factor_multiline_pointers():
    expected = 2 * np.eye(5) - np.eye(5, k=1) - np.eye(5, k=-1)
    assert np.array_equal(read_matrix(DATA / "rsa_5x5_dformat.hb"), expected)


def test_rsa_both_triangles_rejected(tmp_path):
    text = (DATA / "rsa_4x4_ansys.rb").read_text()
    # row index 4 of column 1 -> 1 of column 4 is fine; make column 2 point above the diagonal
    text = text.replace("    1    2    4    2    3    3    4    4",
                        "    1    2    4    1    3    3    4    4")
    (tmp_path / "bad.rb").write_text(text)
    with pytest.raises(InputFileError, match=r"bad\.rb: RSA matrix stores entries of both"):
        read_matrix(tmp_path / "bad.rb")


def test_hb_unsupported_type(tmp_path):
    text = (DATA / "rsa_4x4_ansys.rb").read_text().replace("RSA", "CSA")
    (tmp_path / "c.rb").write_text(text)
    with pytest.raises(InputFileError, match=r"c\.rb: Harwell-Boeing type 'CSA' not supported"):
        read_matrix(tmp_path / "c.rb")


def test_hb_truncated_values(tmp_path):
    lines = (DATA / "rsa_4x4_ansys.rb").read_text().splitlines()
    (tmp_path / "t.rb").write_text("\n".join(lines[:-1]) + "\n")
    with pytest.raises(InputFileError, match=r"t\.rb: .*4 values; header expects 5, 8, 8"):
        read_matrix(tmp_path / "t.rb")


# ----------------------------------------------------------------------- Matrix Market


def test_mtx_general_and_symmetric():
    assert np.array_equal(read_matrix(DATA / "general_3x3.mtx"), A3)
    assert np.array_equal(read_matrix(DATA / "symmetric_4x4.mtx"), S4)


def test_mtx_roundtrip(tmp_path):
    scipy.io.mmwrite(tmp_path / "s.mtx", scipy.sparse.coo_matrix(S4), symmetry="symmetric")
    scipy.io.mmwrite(tmp_path / "g.mtx", A3)
    assert np.array_equal(read_matrix(tmp_path / "s.mtx"), S4)
    assert np.array_equal(read_matrix(tmp_path / "g.mtx"), A3)


# ----------------------------------------------------------------------- DMIG


@pytest.mark.parametrize("name", ["dmig_small.pch", "dmig_large.pch", "dmig_free.pch"])
def test_dmig_formats(name):
    k_ref, m_ref = dmig_expected()
    assert np.array_equal(read_matrix(DATA / name, name="KAAX"), k_ref)
    assert np.array_equal(read_matrix(DATA / name, name="maax"), m_ref)
    k, m = load_superelement(name, DATA)
    assert np.array_equal(k, k_ref)
    assert np.array_equal(m, m_ref)


def test_dmig_grid_order():
    k_ref, _ = dmig_expected()
    k = read_matrix(DATA / "dmig_small.pch", name="KAAX", grid_order=[20, 10])
    perm = np.r_[6:12, 0:6]
    assert np.array_equal(k, k_ref[np.ix_(perm, perm)])
    with pytest.raises(InputFileError, match="grid 10 is not in grid_order"):
        read_matrix(DATA / "dmig_small.pch", name="KAAX", grid_order=[20])


def test_dmig_name_errors():
    with pytest.raises(InputFileError, match=r"dmig_small\.pch: holds DMIG matrices KAAX, MAAX"):
        read_matrix(DATA / "dmig_small.pch")
    with pytest.raises(InputFileError, match=r"no DMIG matrix 'KGG'"):
        read_matrix(DATA / "dmig_small.pch", name="KGG")


def test_dmig_bad_number(tmp_path):
    text = (DATA / "dmig_free.pch").read_text().replace("3.5E+05", "3.5X05")
    (tmp_path / "b.pch").write_text(text)
    with pytest.raises(InputFileError, match=r"b\.pch: line 4: DMIG KAAX value: '3.5X05'"):
        read_matrix(tmp_path / "b.pch", name="KAAX")


def test_dmig_complex_rejected(tmp_path):
    (tmp_path / "c.pch").write_text("DMIG,KAAX,0,6,3,0,,,12\n")
    with pytest.raises(InputFileError, match="only real matrices"):
        read_matrix(tmp_path / "c.pch")


# ----------------------------------------------------------------------- loading


def beam_superelement(length=0.5):
    k, m, _ = fine_beam([0, 0, 0], [length, 0, 0], A=1e-3, Iy=2e-7, Iz=5e-7, J=3e-7,
                        E=2.1e11, G=8e10, rho=7800.0, n_elements=8)
    last = 6 * 8
    kr, mr, _ = guyan(k, m, np.r_[0:6, last : last + 6])
    return kr, mr


@pytest.mark.parametrize("suffix", [".npz", ".mtx", ".pch"])
def test_load_written_superelement(tmp_path, suffix):
    k, m = beam_superelement()
    spec = write_superelement(tmp_path / f"link{suffix}", k, m)
    k2, m2 = load_superelement(spec, tmp_path)
    tol = 1e-9 if suffix == ".pch" else 1e-15
    assert np.max(np.abs(k2 - k)) <= tol * np.max(np.abs(k))
    assert np.max(np.abs(m2 - m)) <= tol * np.max(np.abs(m))
    check_superelement(k2, m2, [0, 0, 0], [0.5, 0, 0], f"link{suffix}")


def test_load_dict_with_names(tmp_path):
    k_ref, m_ref = dmig_expected()
    k, m = load_superelement({"K": "dmig_small.pch", "M": "dmig_large.pch"}, DATA)
    assert np.array_equal(k, k_ref) and np.array_equal(m, m_ref)
    np.savez(tmp_path / "x.npz", stiff=k_ref, mass=m_ref)
    k, m = load_superelement(
        {"K": "x.npz", "M": "x.npz", "K_name": "stiff", "M_name": "mass"}, tmp_path
    )
    assert np.array_equal(k, k_ref) and np.array_equal(m, m_ref)


def test_load_errors(tmp_path):
    with pytest.raises(InputFileError, match=r"nope\.npz: file not found"):
        load_superelement("nope.npz", tmp_path)
    with pytest.raises(InputFileError, match=r"a\.mtx: a single super-element file"):
        load_superelement("a.mtx", tmp_path)
    with pytest.raises(ConfigError, match="expected keys K and M"):
        load_superelement({"K": "a.mtx"}, tmp_path)
    np.savez(tmp_path / "only_k.npz", K=np.eye(12))
    with pytest.raises(InputFileError, match=r"only_k\.npz: no mass matrix \(tried MAAX, MAA"):
        load_superelement("only_k.npz", tmp_path)
    (tmp_path / "x.txt").write_text("1 2")
    with pytest.raises(InputFileError, match=r"x\.txt: unknown matrix format '\.txt'"):
        read_matrix(tmp_path / "x.txt")
    (tmp_path / "bad.mtx").write_text("not a matrix\n")
    with pytest.raises(InputFileError, match=r"bad\.mtx: not a valid Matrix Market"):
        read_matrix(tmp_path / "bad.mtx")


# ----------------------------------------------------------------------- checks


def test_rigid_body_modes_are_rigid():
    r = rigid_body_modes([0.1, -0.2, 0.3], [1.0, 0.5, -0.4])
    # rotation about z moves a point at p by r x p
    assert np.allclose(r[6:9, 5], np.cross([0, 0, 1.0], [1.0, 0.5, -0.4]))
    assert np.allclose(r[9:12, 3:], np.eye(3))


def test_check_accepts_reduced_beam_in_any_frame():
    k, m = beam_superelement()
    check_superelement(k, m, [0, 0, 0], [0.5, 0, 0], "beam")
    # the same link in a frame where the ends are elsewhere
    p1, p2 = np.array([0.2, -0.1, 0.3]), np.array([0.2, 0.4, 0.3])
    kb, mb, _ = fine_beam(p1, p2, A=1e-3, Iy=2e-7, Iz=5e-7, J=3e-7, E=2.1e11, G=8e10,
                          rho=7800.0, n_elements=6)
    kr, mr, _ = guyan(kb, mb, np.r_[0:6, 36:42])
    check_superelement(kr, mr, p1, p2, "beam_y")


def test_check_shape():
    with pytest.raises(ModelError, match=r"^link\.pch: K is 10x10, expected 12x12$"):
        check_superelement(np.eye(10), np.eye(12), [0, 0, 0], [1, 0, 0], "link.pch")


def test_check_symmetry():
    k, m = beam_superelement()
    k = k.copy()
    k[0, 1] += 1e-6 * np.max(np.abs(k))
    with pytest.raises(ModelError, match=r"link\.rb: K is not symmetric"):
        check_superelement(k, m, [0, 0, 0], [0.5, 0, 0], "link.rb")


def test_check_definiteness():
    k, m = beam_superelement()
    with pytest.raises(ModelError, match=r"K is not positive semi-definite"):
        check_superelement(-k, m, [0, 0, 0], [0.5, 0, 0], "s")
    m0 = m.copy()
    m0[3, :] = m0[:, 3] = 0.0  # no torsional inertia at end 1
    with pytest.raises(ModelError, match=r"^s: M is not positive definite"):
        check_superelement(k, m0, [0, 0, 0], [0.5, 0, 0], "s")


def test_check_rigid_body_wrong_units():
    k, m = beam_superelement()
    # end positions given in mm: rotations about y and z are resisted
    with pytest.raises(ModelError, match=r"link: K resists the rigid rotation about y .*units"):
        check_superelement(k, m, [0, 0, 0], [500.0, 0, 0], "link")


def test_check_rigid_body_wrong_dof_order():
    k, m = beam_superelement()
    # [rx ry rz ux uy uz] instead of [ux uy uz rx ry rz]
    perm = np.r_[3:6, 0:3, 9:12, 6:9]
    with pytest.raises(ModelError, match=r"rigid translation along y .*DOF order"):
        check_superelement(k[np.ix_(perm, perm)], m[np.ix_(perm, perm)], [0, 0, 0],
                           [0.5, 0, 0], "link")
