"""Exact (continuous) dynamic stiffness of a uniform 3-D beam (and the theory of its counts).

The clamped-clamped counts are in :mod:`pinflex.core.elements.clamped_counts`, the
Wittrick-Williams algorithm in :mod:`pinflex.core.solvers.ww_count`.

A continuous member is described by its exact frequency-dependent stiffness ``K(omega)``
(12x12, local axes), obtained by solving the member's differential equations in closed form
rather than by interpolating its displacement field. Natural frequencies of a structure
assembled from such members are the values of ``omega`` at which the assembled ``K(omega)`` is
singular; they are found without missing any by the Wittrick-Williams algorithm (Wittrick &
Williams 1971): the number of natural frequencies below ``omega`` is

    J(omega) = J0(omega) + s{K(omega)},

where ``s{K}`` is the number of negative eigenvalues of the assembled dynamic stiffness (its
Sylvester inertia, read off an LDL^T factorisation) and ``J0`` is the sum over members of the
number of natural frequencies of each member with both ends clamped (modes that the nodes do not
see).

Local axes and DOF order: x from end 1 to end 2, y and z principal axes of the section; a node
has the six DOFs ``[ux uy uz rx ry rz]``; the 12x12 matrices are ordered end 1 then end 2.
``Iy`` (second moment about local y) governs bending in the x-z plane (DOFs uz, ry), ``Iz``
governs bending in the x-y plane (DOFs uy, rz). Signs are those of the standard frame element:
in the x-y plane ``rz = duy/dx``, in the x-z plane ``ry = -duz/dx``. At ``omega = 0`` the matrix
equals the static Euler-Bernoulli (or Timoshenko) element stiffness.

Theories:

- axial rod and Saint-Venant torsion: exact (``cot``/``csc``), torsional inertia per unit
  length ``rho*(Iy+Iz)``;
- Bernoulli-Euler bending: the classical closed form in ``cosh``/``cos``, evaluated with power
  series for ``beta*L < 1`` (no cancellation at low frequency) and divided through by
  ``cosh(beta*L)`` above (no overflow at high frequency);
- Timoshenko bending (shear deformation and rotary inertia, Howson & Williams 1973, Banerjee
  1989 give the closed form): evaluated here from the exact solution of the 4x4 first-order
  system ``y' = A y`` (``y = [v, psi, Q, M]``), by the matrix exponential when the growing
  exponent ``alpha*L <= 3`` and otherwise by a basis of decaying/oscillating exponentials, so
  the result is exact (to rounding) and well conditioned at any frequency, below or above the
  cut-off ``omega_c = sqrt(k G A / (rho I))``.

Clamped-clamped counts ``J0``: axial and torsion by the closed form ``ceil(omega L / (pi c)) - 1``;
Bernoulli-Euler bending by Wittrick & Williams' formula ``j = i - (1 - (-1)^i s) / 2`` with
``i = floor(beta L / pi)`` and ``s = sign(1 - cosh(beta L) cos(beta L))``; Timoshenko bending not
by Howson's closed formula but by applying the Wittrick-Williams theorem to the member itself:
it is split into ``n`` equal pieces short enough that a Rayleigh lower bound proves each piece
has no clamped-clamped frequency below ``omega``, so the member's count is exactly the number
of negative eigenvalues of the assembled ``2(n-1)`` interior DOFs (valid below and above the
cut-off frequency).

Cost of :func:`wittrick_williams`: every evaluation of ``J(omega)`` is one assembly plus one
dense LDL^T factorisation, ``O(n^3)`` for ``n`` structure DOFs; each frequency needs about
``log2(omega / (tol * omega))`` evaluations (about 35 for ``tol = 1e-10``), shared between
neighbouring frequencies through a cache of evaluated points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection

import numpy as np
import scipy.linalg

from pinflex.errors import ModelError

__all__ = ["COMPONENTS", "dynamic_stiffness"]

#: Names of the four uncoupled parts of a straight uniform member.
COMPONENTS: tuple[str, ...] = ("axial", "torsion", "bending_xy", "bending_xz")

#: Local DOF indices of each component in the 12x12 matrix.
_COMPONENT_DOFS: dict[str, tuple[int, ...]] = {
    "axial": (0, 6),
    "torsion": (3, 9),
    "bending_xy": (1, 5, 7, 11),
    "bending_xz": (2, 4, 8, 10),
}

# Above this value of beta*L the bending functions are evaluated divided by cosh(beta*L).
_SERIES_LIMIT = 1.0
# Above this value of the growing exponent alpha*L the Timoshenko member uses the
# decaying-exponential basis instead of the matrix exponential.
_EXPM_LIMIT = 3.0
_N_SERIES = 12


def _check_components(components: Collection[str]) -> tuple[str, ...]:
    bad = [c for c in components if c not in COMPONENTS]
    if bad:
        raise ModelError(
            f"continuous member: unknown component {bad[0]!r}; valid: {', '.join(COMPONENTS)}"
        )
    return tuple(components)


def _check_member(omega: float, values: dict[str, float]) -> None:
    if not math.isfinite(omega) or omega < 0.0:
        raise ModelError(f"continuous member: omega = {omega!r} rad/s, expected finite >= 0")
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ModelError(f"continuous member: {name} = {value!r}, expected finite > 0")


def _shear_factors(
    timoshenko: bool, ky: float | None, kz: float | None
) -> tuple[float, float]:
    if not timoshenko:
        return 1.0, 1.0
    if ky is None or kz is None:
        raise ModelError(
            "continuous member: timoshenko=True needs the shear coefficients ky and kz"
        )
    for name, value in (("ky", ky), ("kz", kz)):
        if not (math.isfinite(value) and value > 0.0):
            raise ModelError(f"continuous member: {name} = {value!r}, expected finite > 0")
    return float(ky), float(kz)


# --------------------------------------------------------------------------- rod / shaft


def _x_cot_x(x: float) -> float:
    return 1.0 if x == 0.0 else x / math.tan(x)


def _x_csc_x(x: float) -> float:
    return 1.0 if x == 0.0 else x / math.sin(x)


def _rod(omega: float, L: float, stiffness: float, inertia: float) -> np.ndarray:
    """Exact dynamic stiffness of a rod or shaft.

    Args:
        omega: Circular frequency [rad/s].
        L: Length [m].
        stiffness: ``E*A`` [N] or ``G*J`` [N m^2].
        inertia: ``rho*A`` [kg/m] or ``rho*(Iy+Iz)`` [kg m].

    Returns:
        (2, 2) matrix on (end 1, end 2).

    """
    x = omega * L * math.sqrt(inertia / stiffness)
    a = stiffness / L * _x_cot_x(x)
    b = -stiffness / L * _x_csc_x(x)
    return np.array([[a, b], [b, a]])


# --------------------------------------------------------------------------- Euler bending


def _series(t: float, coeff: Callable[[int], float]) -> float:
    return float(sum(coeff(m) * t**m for m in range(_N_SERIES)))


def _euler_functions(x: float) -> tuple[float, ...]:
    """Return the bending functions of ``x = beta*L``, scaled to be finite everywhere.

    Returns ``(d, f1, f2, f3, f4, f5, f6)`` such that the Bernoulli-Euler dynamic stiffness is
    ``EI/L^3 * x^3 f1/d`` etc., see :func:`_euler_bending`. For ``x < 1`` the functions are the
    power series of ``(1 - cosh cos)/x^4, (cos sinh + sin cosh)/x, sin sinh/x^2,
    (sin + sinh)/x, (cosh - cos)/x^2, (sin cosh - cos sinh)/x^3, (sinh - sin)/x^3`` multiplied by
    ``x^4``, ``x``, ... so that no power of ``x`` has to be divided out; for ``x >= 1`` they are
    the plain functions divided by ``cosh x``.
    """
    f = math.factorial
    if x < _SERIES_LIMIT:
        t = x**4
        d = _series(t, lambda m: (-1.0) ** m * 4.0 ** (m + 1) / f(4 * m + 4))
        f1 = _series(t, lambda m: 2.0 * (-4.0) ** m / f(4 * m + 1))
        f2 = _series(t, lambda m: 2.0 * (-4.0) ** m / f(4 * m + 2))
        f3 = _series(t, lambda m: 2.0 / f(4 * m + 1))
        f4 = _series(t, lambda m: 2.0 / f(4 * m + 2))
        f5 = _series(t, lambda m: 4.0 * (-4.0) ** m / f(4 * m + 3))
        f6 = _series(t, lambda m: 2.0 / f(4 * m + 3))
        return d, f1, f2, f3, f4, f5, f6
    e = math.exp(-x)
    sech = 2.0 * e / (1.0 + e * e)
    tanh = (1.0 - e * e) / (1.0 + e * e)
    s, c = math.sin(x), math.cos(x)
    d = sech - c
    return (
        d / x**4,
        (c * tanh + s) / x,
        s * tanh / x**2,
        (s * sech + tanh) / x,
        (1.0 - c * sech) / x**2,
        (s - c * tanh) / x**3,
        (tanh - s * sech) / x**3,
    )


def _euler_bending(omega: float, L: float, EI: float, rhoA: float) -> np.ndarray:
    """Exact Bernoulli-Euler dynamic stiffness in the x-y plane.

    Args:
        omega: Circular frequency [rad/s].
        L: Length [m].
        EI: Bending stiffness [N m^2].
        rhoA: Mass per unit length [kg/m].

    Returns:
        (4, 4) matrix on ``(v1, theta1, v2, theta2)`` with ``theta = dv/dx``.

    """
    x = L * (rhoA * omega**2 / EI) ** 0.25
    d, f1, f2, f3, f4, f5, f6 = _euler_functions(x)
    k11 = EI / L**3 * f1 / d
    k12 = EI / L**2 * f2 / d
    k13 = -EI / L**3 * f3 / d
    k14 = EI / L**2 * f4 / d
    k22 = EI / L * f5 / d
    k24 = EI / L * f6 / d
    return np.array(
        [
            [k11, k12, k13, k14],
            [k12, k22, -k14, k24],
            [k13, -k14, k11, -k12],
            [k14, k24, -k12, k22],
        ]
    )


# --------------------------------------------------------------------------- Timoshenko


def _timoshenko_nondimensional(b2: float, r2: float, s2: float) -> np.ndarray:
    """Non-dimensional Timoshenko dynamic stiffness ``Kt`` (see :func:`_timoshenko_bending`).

    Args:
        b2: ``rho A omega^2 L^4 / (E I)``.
        r2: ``I / (A L^2)`` (rotary inertia).
        s2: ``E I / (k G A L^2)`` (shear flexibility).

    Returns:
        (4, 4) symmetric matrix on ``(v1/L, psi1, v2/L, psi2)``.

    """
    beta2 = 0.5 * b2 * (r2 + s2) + math.sqrt(0.25 * b2 * b2 * (r2 - s2) ** 2 + b2)
    mu_plus = b2 * (1.0 - b2 * r2 * s2) / beta2 if beta2 > 0.0 else 0.0
    if mu_plus <= _EXPM_LIMIT**2:
        a = np.array(
            [
                [0.0, 1.0, s2, 0.0],
                [0.0, 0.0, 0.0, 1.0],
                [-b2, 0.0, 0.0, 0.0],
                [0.0, -b2 * r2, -1.0, 0.0],
            ]
        )
        t = scipy.linalg.expm(a)
        t11, t12, t21, t22 = t[:2, :2], t[:2, 2:], t[2:, :2], t[2:, 2:]
        g11 = np.linalg.solve(t12, t11)
        g12 = -np.linalg.solve(t12, np.eye(2))
        g22 = np.linalg.solve(t12.T, t22.T).T
        kt = np.block([[g11, g12], [t21 - t22 @ np.linalg.solve(t12, t11), g22]])
    else:
        alpha, beta = math.sqrt(mu_plus), math.sqrt(beta2)
        lam = np.array([alpha, -alpha, 1j * beta, -1j * beta])
        psi = lam**2 + s2 * b2
        v = np.vstack([lam, psi, -b2 * np.ones(4), lam * psi])
        v = v / np.max(np.abs(v), axis=0)
        shift = np.array([1.0, 0.0, 0.0, 0.0])
        y0 = v * np.exp(lam * (0.0 - shift))
        y1 = v * np.exp(lam * (1.0 - shift))
        dmat = np.vstack([y0[:2], y1[:2]])
        fmat = np.vstack([-y0[2:], y1[2:]])
        kt = np.linalg.solve(dmat.T, fmat.T).T.real
    return kt


def _timoshenko_bending(
    omega: float, L: float, EI: float, kGA: float, rhoA: float, rhoI: float
) -> np.ndarray:
    """Exact Timoshenko dynamic stiffness in the x-y plane.

    Args:
        omega: Circular frequency [rad/s].
        L: Length [m].
        EI: Bending stiffness [N m^2].
        kGA: Shear stiffness [N].
        rhoA: Mass per unit length [kg/m].
        rhoI: Rotary inertia per unit length [kg m].

    Returns:
        (4, 4) matrix on ``(v1, psi1, v2, psi2)`` (``psi`` rotation of the section).

    """
    b2 = rhoA * omega**2 * L**4 / EI
    r2 = rhoI / (rhoA * L**2)
    s2 = EI / (kGA * L**2)
    scale = np.array([1.0 / L, 1.0, 1.0 / L, 1.0])
    k = EI / L * scale[:, None] * _timoshenko_nondimensional(b2, r2, s2) * scale[None, :]
    return 0.5 * (k + k.T)


# --------------------------------------------------------------------------- member API


def _plane_xz(k: np.ndarray) -> np.ndarray:
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    return sign[:, None] * k * sign[None, :]


def dynamic_stiffness(
    omega: float,
    L: float,
    A: float,
    Iy: float,
    Iz: float,
    J: float,
    E: float,
    G: float,
    rho: float,
    ky: float | None = None,
    kz: float | None = None,
    timoshenko: bool = False,
) -> np.ndarray:
    """Exact dynamic stiffness of a uniform straight beam in local axes.

    Args:
        omega: Circular frequency [rad/s], ``>= 0``.
        L: Length [m].
        A: Cross-section area [m^2].
        Iy: Second moment of area about local y [m^4] (bending in the x-z plane).
        Iz: Second moment of area about local z [m^4] (bending in the x-y plane).
        J: Torsion constant [m^4].
        E: Young's modulus [Pa].
        G: Shear modulus [Pa].
        rho: Density [kg/m^3].
        ky: Shear coefficient for shear along y (bending in x-y, with ``Iz``) [-]; needed
            only when ``timoshenko`` is true.
        kz: Shear coefficient for shear along z (bending in x-z, with ``Iy``) [-].
        timoshenko: Use Timoshenko bending (shear deformation and rotary inertia) instead of
            Bernoulli-Euler.

    Returns:
        (12, 12) symmetric matrix [N/m, N, N m] on ``[ux uy uz rx ry rz]`` of end 1 then end 2.
        Entries are infinite-valued (numerically huge) at the member's clamped-clamped natural
        frequencies.

    Raises:
        ModelError: A property is not positive or ``omega`` is negative.

    """
    _check_member(
        omega, {"L": L, "A": A, "Iy": Iy, "Iz": Iz, "J": J, "E": E, "G": G, "rho": rho}
    )
    ky_, kz_ = _shear_factors(timoshenko, ky, kz)
    k = np.zeros((12, 12))
    ax = list(_COMPONENT_DOFS["axial"])
    to = list(_COMPONENT_DOFS["torsion"])
    xy = list(_COMPONENT_DOFS["bending_xy"])
    xz = list(_COMPONENT_DOFS["bending_xz"])
    k[np.ix_(ax, ax)] = _rod(omega, L, E * A, rho * A)
    k[np.ix_(to, to)] = _rod(omega, L, G * J, rho * (Iy + Iz))
    if timoshenko:
        kb_xy = _timoshenko_bending(omega, L, E * Iz, ky_ * G * A, rho * A, rho * Iz)
        kb_xz = _timoshenko_bending(omega, L, E * Iy, kz_ * G * A, rho * A, rho * Iy)
    else:
        kb_xy = _euler_bending(omega, L, E * Iz, rho * A)
        kb_xz = _euler_bending(omega, L, E * Iy, rho * A)
    k[np.ix_(xy, xy)] = kb_xy
    k[np.ix_(xz, xz)] = _plane_xz(kb_xz)
    return k
