"""Two-node 3-D beam elements: Euler-Bernoulli and Timoshenko, stiffness and mass.

Local frame convention (the spec's): local x runs from node 1 to node 2; local z is a
reference direction (the link frame's z axis) made perpendicular to x, or the link's x
axis when the beam runs along that z; local y = z cross x. ``Iy`` is the second moment
about local y and governs bending in the local x-z plane (displacement w, rotation ry);
``Iz`` is about local z and governs bending in the x-y plane (v, rz).

Element DOFs, in local and in world axes alike: [ux uy uz rx ry rz] of node 1, then of
node 2. All functions are batched: ``n`` elements at once, arrays of shape ``(n,)`` for
properties and ``(n, 12, 12)`` for matrices.

Mass: consistent (default) or lumped. The consistent Euler mass has translational
inertia only in bending (no rotary inertia), axial and torsional inertia with the
torsional inertia rho*(Iy+Iz) per unit length. The Timoshenko element (shear
deformation, shear factors ky and kz) adds rotary inertia; its matrices are those of
Przemieniecki (1968) and Archer with the shear parameter phi = 12 E I / (k G A L^2).
The lumped mass puts half of each element's mass on each node, half its torsional
inertia, and a rotary inertia of m L^2 / 78 per node for bending (HRZ diagonal
scaling of the consistent matrix; plus rho I L / 2 for Timoshenko).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]

THEORIES = ("euler", "timoshenko")

# Indices of the two bending planes in the 12 local DOFs: (v1, rz1, v2, rz2), (w1, ry1, w2, ry2).
_XY = np.array([1, 5, 7, 11])
_XZ = np.array([2, 4, 8, 10])
# In the x-z plane, ry = -dw/dx: the coupling terms change sign.
_FLIP = np.array([1.0, -1.0, 1.0, -1.0])


@dataclass(frozen=True)
class ElementProps:
    """Properties of ``n`` beam elements (each field an array of shape (n,)).

    Attributes:
        L: length [m].
        A: area [m^2].
        Iy: second moment about local y [m^4].
        Iz: second moment about local z [m^4].
        J: torsion constant [m^4].
        E: Young's modulus [Pa].
        G: shear modulus [Pa].
        rho: density [kg/m^3].
        ky: shear-area factor along y [-] (Timoshenko only).
        kz: shear-area factor along z [-] (Timoshenko only).
    """

    L: FloatArray
    A: FloatArray
    Iy: FloatArray
    Iz: FloatArray
    J: FloatArray
    E: FloatArray
    G: FloatArray
    rho: FloatArray
    ky: FloatArray
    kz: FloatArray


def _plane_stiffness(EI: FloatArray, L: FloatArray, phi: FloatArray) -> FloatArray:
    """Bending stiffness (n, 4, 4) on (v1, t1, v2, t2) with t = dv/dx (shear-corrected)."""
    a = EI / ((1.0 + phi) * L**3)
    k = np.empty((L.size, 4, 4))
    L2 = L * L
    k[:, 0, 0] = 12 * a
    k[:, 0, 1] = 6 * L * a
    k[:, 0, 2] = -12 * a
    k[:, 0, 3] = 6 * L * a
    k[:, 1, 1] = (4 + phi) * L2 * a
    k[:, 1, 2] = -6 * L * a
    k[:, 1, 3] = (2 - phi) * L2 * a
    k[:, 2, 2] = 12 * a
    k[:, 2, 3] = -6 * L * a
    k[:, 3, 3] = (4 + phi) * L2 * a
    return _symmetrize(k)


def _plane_mass(
    rhoA: FloatArray, rhoI: FloatArray, L: FloatArray, phi: FloatArray, rotary: bool
) -> FloatArray:
    """Consistent bending mass (n, 4, 4) on (v1, t1, v2, t2), with optional rotary inertia."""
    p = phi
    c = rhoA * L / (1.0 + p) ** 2
    m = np.empty((L.size, 4, 4))
    m11 = 13 / 35 + 7 * p / 10 + p * p / 3
    m12 = (11 / 210 + 11 * p / 120 + p * p / 24) * L
    m13 = 9 / 70 + 3 * p / 10 + p * p / 6
    m14 = -(13 / 420 + 3 * p / 40 + p * p / 24) * L
    m22 = (1 / 105 + p / 60 + p * p / 120) * L * L
    m24 = -(1 / 140 + p / 60 + p * p / 120) * L * L
    m[:, 0, 0] = m11
    m[:, 0, 1] = m12
    m[:, 0, 2] = m13
    m[:, 0, 3] = m14
    m[:, 1, 1] = m22
    m[:, 1, 2] = -m14
    m[:, 1, 3] = m24
    m[:, 2, 2] = m11
    m[:, 2, 3] = -m12
    m[:, 3, 3] = m22
    m *= c[:, None, None]
    if rotary:
        r = rhoI / (L * (1.0 + p) ** 2)
        q = np.empty_like(m)
        r12 = (1 / 10 - p / 2) * L
        r22 = (2 / 15 + p / 6 + p * p / 3) * L * L
        r24 = -(1 / 30 + p / 6 - p * p / 6) * L * L
        q[:, 0, 0] = 6 / 5
        q[:, 0, 1] = r12
        q[:, 0, 2] = -6 / 5
        q[:, 0, 3] = r12
        q[:, 1, 1] = r22
        q[:, 1, 2] = -r12
        q[:, 1, 3] = r24
        q[:, 2, 2] = 6 / 5
        q[:, 2, 3] = -r12
        q[:, 3, 3] = r22
        m += q * r[:, None, None]
    return _symmetrize(m)


def _symmetrize(a: FloatArray) -> FloatArray:
    """Fill the lower triangle of (n, k, k) arrays whose upper triangle is set."""
    iu = np.triu_indices(a.shape[1], 1)
    a[:, iu[1], iu[0]] = a[:, iu[0], iu[1]]
    return a


def _shear_phi(p: ElementProps, theory: str) -> tuple[FloatArray, FloatArray]:
    if theory == "euler":
        zero = np.zeros_like(p.L)
        return zero, zero
    phi_y = 12.0 * p.E * p.Iz / (p.ky * p.G * p.A * p.L**2)  # bending in x-y (shear along y)
    phi_z = 12.0 * p.E * p.Iy / (p.kz * p.G * p.A * p.L**2)  # bending in x-z (shear along z)
    return phi_y, phi_z


def local_stiffness(p: ElementProps, theory: str = "euler") -> FloatArray:
    """Local stiffness matrices of ``n`` elements.

    Args:
        p: element properties, arrays of shape (n,).
        theory: ``"euler"`` or ``"timoshenko"``.

    Returns:
        (n, 12, 12) stiffness [N/m, N, N m] in local axes.
    """
    _check_theory(theory)
    n = p.L.size
    k = np.zeros((n, 12, 12))
    ea = p.E * p.A / p.L
    gj = p.G * p.J / p.L
    for (i, j), s in (((0, 0), 1), ((0, 6), -1), ((6, 6), 1)):
        k[:, i, j] = s * ea
        k[:, i + 3, j + 3] = s * gj
    k[:, 6, 0] = -ea
    k[:, 9, 3] = -gj
    phi_y, phi_z = _shear_phi(p, theory)
    kxy = _plane_stiffness(p.E * p.Iz, p.L, phi_y)
    kxz = _plane_stiffness(p.E * p.Iy, p.L, phi_z) * np.outer(_FLIP, _FLIP)
    k[:, _XY[:, None], _XY[None, :]] = kxy
    k[:, _XZ[:, None], _XZ[None, :]] = kxz
    return k


def local_mass(p: ElementProps, theory: str = "euler", lumped: bool = False) -> FloatArray:
    """Local mass matrices of ``n`` elements.

    Args:
        p: element properties, arrays of shape (n,).
        theory: ``"euler"`` (no rotary inertia in bending) or ``"timoshenko"`` (with it).
        lumped: diagonal lumped mass instead of the consistent one.

    Returns:
        (n, 12, 12) mass [kg, kg m, kg m^2] in local axes.
    """
    _check_theory(theory)
    n = p.L.size
    m = np.zeros((n, 12, 12))
    mass = p.rho * p.A * p.L
    tors = p.rho * (p.Iy + p.Iz) * p.L
    rotary = theory == "timoshenko"
    if lumped:
        half = mass / 2.0
        rot = mass * p.L**2 / 78.0
        for node in (0, 6):
            for d in (0, 1, 2):
                m[:, node + d, node + d] = half
            m[:, node + 3, node + 3] = tors / 2.0
            m[:, node + 4, node + 4] = rot + (p.rho * p.Iy * p.L / 2.0 if rotary else 0.0)
            m[:, node + 5, node + 5] = rot + (p.rho * p.Iz * p.L / 2.0 if rotary else 0.0)
        return m
    for (i, j), c in (((0, 0), 1 / 3), ((0, 6), 1 / 6), ((6, 0), 1 / 6), ((6, 6), 1 / 3)):
        m[:, i, j] = c * mass
        m[:, i + 3, j + 3] = c * tors
    phi_y, phi_z = _shear_phi(p, theory)
    mxy = _plane_mass(p.rho * p.A, p.rho * p.Iz, p.L, phi_y, rotary)
    mxz = _plane_mass(p.rho * p.A, p.rho * p.Iy, p.L, phi_z, rotary) * np.outer(_FLIP, _FLIP)
    m[:, _XY[:, None], _XY[None, :]] = mxy
    m[:, _XZ[:, None], _XZ[None, :]] = mxz
    return m


def local_axes(x1: FloatArray, x2: FloatArray, z_ref: FloatArray) -> FloatArray:
    """Rotation matrices whose rows are the local x, y, z axes in world coordinates.

    Args:
        x1: (n, 3) node-1 positions [m].
        x2: (n, 3) node-2 positions [m].
        z_ref: (n, 3) reference z direction (the link frame's z axis), and the fallback
            used when x is parallel to it is the link's x axis: pass (n, 2, 3) to give both
            ``[z_ref, x_fallback]``; with (n, 3) a world axis is used as fallback.

    Returns:
        (n, 3, 3) matrices ``R`` with ``u_local = R @ u_world``.

    Raises:
        ModelError: an element has zero length.
    """
    x1 = np.atleast_2d(x1)
    x2 = np.atleast_2d(x2)
    d = x2 - x1
    L = np.linalg.norm(d, axis=1)
    if np.any(L <= 1e-12):
        raise ModelError("zero-length beam element (its two nodes coincide)")
    ex = d / L[:, None]
    refs = np.asarray(z_ref, dtype=float)
    if refs.ndim == 2:
        fallback = np.where(
            (np.abs(ex[:, 0]) < 0.9)[:, None], np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
        )
        refs = np.stack([refs, fallback], axis=1)
    z = refs[:, 0] - np.sum(refs[:, 0] * ex, axis=1)[:, None] * ex
    bad = np.linalg.norm(z, axis=1) < 1e-6 * np.linalg.norm(refs[:, 0], axis=1).clip(1e-300)
    if np.any(bad):
        alt = refs[:, 1] - np.sum(refs[:, 1] * ex, axis=1)[:, None] * ex
        z = np.where(bad[:, None], alt, z)
    z /= np.linalg.norm(z, axis=1)[:, None]
    y = np.cross(z, ex)
    return np.stack([ex, y, z], axis=1)


def axes_of(x1: FloatArray, x2: FloatArray, z_ref: FloatArray, x_ref: FloatArray) -> FloatArray:
    """Local axes of one element (rows), as :func:`local_axes` for a single element.

    Args:
        x1: (3,) node 1 [m].
        x2: (3,) node 2 [m].
        z_ref: (3,) reference z direction.
        x_ref: (3,) fallback when the element runs along ``z_ref``.

    Raises:
        ModelError: zero length.
    """
    d = x2 - x1
    L = float(np.sqrt(d @ d))
    if L <= 1e-12:
        raise ModelError("zero-length beam element (its two nodes coincide)")
    ex = d / L
    z = z_ref - (z_ref @ ex) * ex
    nz = float(np.sqrt(z @ z))
    if nz < 1e-6 * float(np.sqrt(z_ref @ z_ref)):
        z = x_ref - (x_ref @ ex) * ex
        nz = float(np.sqrt(z @ z))
    z = z / nz
    y = np.array([z[1] * ex[2] - z[2] * ex[1], z[2] * ex[0] - z[0] * ex[2],
                  z[0] * ex[1] - z[1] * ex[0]])
    return np.array([ex, y, z])


def assemble_chain(elements: FloatArray, sparse: bool = False) -> FloatArray | sp.csr_matrix:
    """Assemble (n, 12, 12) matrices of elements in a chain (element e joins nodes e, e+1).

    Args:
        elements: (n, 12, 12) element matrices over their two nodes' DOFs.
        sparse: a CSR matrix from the elements' COO triplets (for a finely meshed link:
            a dense 6006-row matrix, 1000 elements, is 288 MB, its band 0.6 MB).

    Returns:
        (6 (n + 1), 6 (n + 1)) matrix over the nodes' DOFs in node order.
    """
    n = elements.shape[0]
    N = 6 * (n + 1)
    if sparse:
        idx = 6 * np.arange(n)[:, None] + np.arange(12)[None, :]  # (n, 12) each element's DOFs
        rows = np.repeat(idx, 12, axis=1).ravel()  # entry (i, j) of element e: idx[e, i]
        cols = np.tile(idx, (1, 12)).ravel()  # and idx[e, j]
        return sp.csr_matrix((elements.ravel(), (rows, cols)), shape=(N, N))  # summed
    out = np.zeros((N, N))
    for e in range(n):
        out[6 * e : 6 * e + 12, 6 * e : 6 * e + 12] += elements[e]
    return out


def to_world(local: FloatArray, R: FloatArray) -> FloatArray:
    """Rotate (n, 12, 12) local element matrices to world axes: ``T^T A T``.

    Args:
        local: (n, 12, 12) matrices in local axes.
        R: (n, 3, 3) rotations from :func:`local_axes`.
    """
    n = local.shape[0]
    T = np.zeros((n, 12, 12))
    for b in range(4):
        T[:, 3 * b : 3 * b + 3, 3 * b : 3 * b + 3] = R
    return np.einsum("nji,njk,nkl->nil", T, local, T, optimize=True)


def _check_theory(theory: str) -> None:
    if theory not in THEORIES:
        raise ModelError(f"beam theory {theory!r} is unknown; valid: {', '.join(THEORIES)}")
