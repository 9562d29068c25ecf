"""Model reduction of a link's finite-element model onto its two end nodes.

- :func:`guyan`: static (Guyan) condensation onto boundary DOFs. The reduced matrices give
  natural frequencies that are upper bounds of the full model's (Rayleigh-Ritz).
- :func:`craig_bampton`: boundary DOFs plus ``n_modes`` fixed-interface modes (mass
  normalised); exact for the static response and converging quickly in frequency.
- the writer of the reduced ``K``, ``M`` (``.npz``, ``.mtx``, DMIG) is
  :func:`pinflex.io.matrices.write_superelement`.
- :func:`fine_beam`: a finely discretised straight 3-D Euler-Bernoulli beam (12-DOF frame
  elements, consistent mass) between two points, the reference model used to make and test
  super-elements.

Full-model DOFs are ordered by node then ``[ux uy uz rx ry rz]``. Reductions never form an
inverse: the interior stiffness is factorised once (Cholesky when dense, sparse LU when
sparse) and solved against the interior-boundary coupling.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
from numpy.typing import ArrayLike, NDArray

from pinflex.core.chains import boundary_block
from pinflex.core.elements import beam
from pinflex.core.solvers.sturm import lowest_checked
from pinflex.core.storage import DENSE_MAX
from pinflex.errors import AnalysisError, ModelError

__all__ = ["craig_bampton", "fine_beam", "guyan"]

FloatArray = NDArray[np.float64]
MatrixLike = Any  # dense array-like or scipy.sparse matrix/array



def _as_matrix(a: MatrixLike) -> FloatArray | scipy.sparse.csc_matrix:
    if scipy.sparse.issparse(a):
        return scipy.sparse.csc_matrix(a, dtype=float)
    return np.asarray(a, dtype=float)


def _partition(
    K: MatrixLike, boundary: Sequence[int] | ArrayLike, what: str
) -> tuple[Any, np.ndarray, np.ndarray]:
    k = _as_matrix(K)
    n = k.shape[0]
    if k.ndim != 2 or k.shape[1] != n:
        raise ModelError(f"{what}: matrix is {k.shape[0]}x{k.shape[1]}, expected square")
    b = np.asarray(boundary, dtype=int).ravel()
    if b.size == 0 or np.any(b < 0) or np.any(b >= n) or np.unique(b).size != b.size:
        raise ModelError(f"{what}: boundary DOFs must be distinct indices in [0, {n})")
    interior = np.setdiff1d(np.arange(n), b)
    return k, b, interior


def _block(a: Any, rows: np.ndarray, cols: np.ndarray) -> Any:
    if scipy.sparse.issparse(a):
        return a[rows][:, cols]
    return a[np.ix_(rows, cols)]


def _dense(a: Any) -> FloatArray:
    return np.asarray(a.toarray() if scipy.sparse.issparse(a) else a, dtype=float)


def symmetric_part(a: FloatArray) -> FloatArray:
    """``(a + a^T) / 2``: a product meant symmetric, its rounding made so exactly."""
    return 0.5 * (a + a.T)


def _static_modes(k: Any, b: np.ndarray, i: np.ndarray, what: str) -> FloatArray:
    """Return ``-Kii^-1 Kib`` (interior response to unit boundary displacements)."""
    kib = _dense(_block(k, i, b))
    kii = _block(k, i, i)
    if scipy.sparse.issparse(kii):
        try:
            lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(kii))
        except RuntimeError as exc:
            raise AnalysisError(
                f"{what}: interior stiffness is singular (the boundary DOFs do not restrain "
                f"every rigid-body motion): {exc}"
            ) from None
        return -np.asarray(lu.solve(kib))
    try:
        factor = scipy.linalg.cho_factor(kii)
    except np.linalg.LinAlgError:
        raise AnalysisError(
            f"{what}: interior stiffness is not positive definite (the boundary DOFs do not "
            "restrain every rigid-body motion)"
        ) from None
    return -np.asarray(scipy.linalg.cho_solve(factor, kib))


def _transform(
    n: int, b: np.ndarray, i: np.ndarray, psi: FloatArray, phi: FloatArray
) -> FloatArray:
    t = np.zeros((n, b.size + phi.shape[1]))
    t[b, np.arange(b.size)] = 1.0
    t[i, : b.size] = psi
    t[i, b.size :] = phi
    return t


def _project(a: Any, t: FloatArray) -> FloatArray:
    at = a @ t
    return symmetric_part(t.T @ np.asarray(at))


def guyan(
    K: MatrixLike, M: MatrixLike, boundary: Sequence[int] | ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Condense statically (Guyan) onto boundary DOFs.

    Args:
        K: (n, n) symmetric stiffness [N/m, N, N m], dense or scipy.sparse.
        M: (n, n) symmetric mass [kg, kg m, kg m^2], same storage.
        boundary: (nb,) indices of the retained DOFs, in the order wanted in the result.

    Returns:
        ``(Kr, Mr, T)``: (nb, nb) reduced stiffness and mass and the (n, nb) transformation
        ``u = T u_b`` (``T[boundary] = I``).

    Raises:
        ModelError: Bad boundary indices or non-square matrix.
        AnalysisError: The interior stiffness is singular.

    """
    k, b, i = _partition(K, boundary, "guyan")
    m = _as_matrix(M)
    psi = _static_modes(k, b, i, "guyan")
    t = _transform(k.shape[0], b, i, psi, np.zeros((i.size, 0)))
    return _project(k, t), _project(m, t), t


def _fixed_interface_modes(kii: Any, mii: Any, n_modes: int) -> tuple[FloatArray, FloatArray]:
    size = kii.shape[0]
    if scipy.sparse.issparse(kii) and size > DENSE_MAX and n_modes < size - 1:
        kc, mc = scipy.sparse.csc_matrix(kii), scipy.sparse.csc_matrix(mii)

        def lowest(pairs: int, attempt: int) -> tuple[FloatArray, FloatArray]:
            v0 = np.random.default_rng(attempt).standard_normal(size)  # the same digits
            w, v = scipy.sparse.linalg.eigsh(kc, k=pairs, M=mc, sigma=0.0, which="LM", v0=v0)
            # Rayleigh-Ritz on the converged vectors: sorts them and makes them exactly
            # M-orthonormal even for repeated eigenvalues.
            kr = symmetric_part(v.T @ (kc @ v))
            mr = symmetric_part(v.T @ (mc @ v))
            w, q = scipy.linalg.eigh(kr, mr)
            return w, v @ q

        # checked by a Sturm count (a link's modes come in close pairs, of which eigsh can
        # leave one out)
        return lowest_checked(lowest, kc, mc, n_modes, "a link's fixed-interface modes")
    w, v = scipy.linalg.eigh(_dense(kii), _dense(mii), subset_by_index=[0, n_modes - 1])
    return w, v


def craig_bampton(
    K: MatrixLike, M: MatrixLike, boundary: Sequence[int] | ArrayLike, n_modes: int,
    lengths: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reduce by Craig-Bampton: boundary DOFs plus fixed-interface modal coordinates.

    Fixed-interface modes are computed by ``scipy.linalg.eigh`` (``subset_by_index``) for
    dense or small interiors, and by ``scipy.sparse.linalg.eigsh`` in shift-invert mode
    (``sigma=0``) for sparse interiors larger than
    :data:`~pinflex.core.storage.DENSE_MAX`.

    Args:
        K: (n, n) symmetric stiffness, dense or scipy.sparse.
        M: (n, n) symmetric mass.
        boundary: (nb,) indices of the boundary DOFs.
        n_modes: Number of fixed-interface modes kept, ``0 <= n_modes < n - nb``.
        lengths: (m - 1,) for a straight chain of two-node elements along its local x
            axis, its elements' lengths [m] (the boundary whole nodes, in order): the
            boundary block of ``Kr`` is condensed by flexibilities
            (:func:`pinflex.core.chains.chain_condensation`), which keeps its digits on a
            fine mesh; None: ``T^T K T``.

    Returns:
        ``(Kr, Mr, T)``: (nb+n_modes, nb+n_modes) reduced matrices, DOFs ordered boundary then
        modal (mass-normalised modes, so the modal block of ``Kr`` is ``diag(omega_i^2)``
        [rad^2/s^2] and of ``Mr`` the identity), and the (n, nb+n_modes) transformation.

    Raises:
        ModelError: Bad boundary indices or ``n_modes``.
        AnalysisError: The interior stiffness is singular.

    """
    k, b, i = _partition(K, boundary, "craig_bampton")
    if not 0 <= int(n_modes) < i.size:
        raise ModelError(
            f"craig_bampton: n_modes = {n_modes}, expected 0 <= n_modes < {i.size} "
            "(the number of interior DOFs)"
        )
    m = _as_matrix(M)
    psi = _static_modes(k, b, i, "craig_bampton")
    if n_modes > 0:
        _, phi = _fixed_interface_modes(_block(k, i, i), _block(m, i, i), int(n_modes))
    else:
        phi = np.zeros((i.size, 0))
    t = _transform(k.shape[0], b, i, psi, phi)
    kr = _project(k, t)
    # The boundary-modal coupling of K vanishes exactly in theory; remove the rounding.
    kr[: b.size, b.size :] = 0.0
    kr[b.size :, : b.size] = 0.0
    block = boundary_block(k, lengths, b)
    if block is not None:
        kr[: b.size, : b.size] = block
    return kr, _project(m, t), t


def fine_beam(
    p1: ArrayLike,
    p2: ArrayLike,
    A: float,
    Iy: float,
    Iz: float,
    J: float,
    E: float,
    G: float,
    rho: float,
    n_elements: int,
    z_ref: ArrayLike | None = None,
    taper: tuple[float, float] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Build a finely discretised straight Euler-Bernoulli beam between two points.

    Local axes: x from ``p1`` to ``p2``, z the component of ``z_ref`` normal to x (default
    the z axis; world x then y are the fallbacks when ``z_ref`` is parallel to the beam),
    y = z cross x. ``Iy`` governs bending in the local x-z plane, ``Iz`` in x-y.

    Args:
        p1: (3,) position of the first end [m], in the frame of the result.
        p2: (3,) position of the second end [m].
        A: Area [m^2] (at ``p1`` when tapered).
        Iy: Second moment about local y [m^4].
        Iz: Second moment about local z [m^4].
        J: Torsion constant [m^4].
        E: Young's modulus [Pa].
        G: Shear modulus [Pa].
        rho: Density [kg/m^3].
        n_elements: Number of equal elements.
        z_ref: (3,) reference direction for local z.
        taper: ``(s1, s2)`` scale factors of the section's linear dimensions at ``p1`` and
            ``p2``, interpolated linearly and evaluated at each element's midpoint (area
            scales as ``s^2``, second moments and J as ``s^4``). ``None`` is uniform.

    Returns:
        ``(K, M, nodes)``: (6N, 6N) stiffness and consistent mass in the frame of ``p1, p2``,
        DOFs by node (node 0 at ``p1``, node N-1 = n_elements at ``p2``) then
        ``[ux uy uz rx ry rz]``, and the (N, 3) node positions [m], N = n_elements + 1.
        The two ends are DOFs ``0..5`` and ``6*n_elements .. 6*n_elements+5``.

    Raises:
        ModelError: Zero length, non-positive property or ``n_elements < 1``.

    """
    a = np.asarray(p1, dtype=float).reshape(3)
    b = np.asarray(p2, dtype=float).reshape(3)
    if int(n_elements) < 1:
        raise ModelError(f"fine_beam: n_elements = {n_elements}, expected >= 1")
    for name, value in (("A", A), ("Iy", Iy), ("Iz", Iz), ("J", J), ("E", E), ("G", G),
                        ("rho", rho)):
        if not value > 0.0:
            raise ModelError(f"fine_beam: {name} = {value!r}, expected > 0")
    ne = int(n_elements)
    if np.linalg.norm(b - a) <= 1e-12:
        raise ModelError("fine_beam: p1 and p2 coincide")
    zr = np.array([0.0, 0.0, 1.0]) if z_ref is None else np.asarray(z_ref, dtype=float)
    fallback = np.array([1.0, 0.0, 0.0])
    if abs(float(np.dot((b - a) / np.linalg.norm(b - a), fallback))) > 1 - 1e-9:
        fallback = np.array([0.0, 1.0, 0.0])
    r = beam.axes_of(a, b, zr, fallback)
    length = float(np.linalg.norm(b - a)) / ne
    nodes = a + np.linspace(0.0, 1.0, ne + 1)[:, None] * (b - a)
    s1, s2 = (1.0, 1.0) if taper is None else (float(taper[0]), float(taper[1]))
    sc = s1 + (s2 - s1) * (np.arange(ne) + 0.5) / ne
    ones = np.ones(ne)
    props = beam.ElementProps(length * ones, A * sc**2, Iy * sc**4, Iz * sc**4, J * sc**4,
                              E * ones, G * ones, rho * ones, ones, ones)
    R = np.broadcast_to(r, (ne, 3, 3))
    k = beam.assemble_chain(beam.to_world(beam.local_stiffness(props, "euler"), R))
    m = beam.assemble_chain(beam.to_world(beam.local_mass(props, "euler"), R))
    return symmetric_part(k), symmetric_part(m), nodes
