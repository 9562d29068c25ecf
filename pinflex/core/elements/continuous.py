"""Exact (continuous) dynamic stiffness of a uniform 3-D beam and the Wittrick-Williams algorithm.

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
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from pinflex.errors import AnalysisError, ModelError

__all__ = [
    "COMPONENTS",
    "MemberCounts",
    "clamped_clamped_count",
    "clamped_clamped_counts",
    "dynamic_stiffness",
    "mode_shape",
    "negative_eigenvalue_count",
    "wittrick_williams",
]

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


@dataclass(frozen=True)
class MemberCounts:
    """Clamped-clamped natural frequency counts of one member below a frequency.

    Attributes:
        axial: Count of the axial rod.
        torsion: Count of the torsion shaft.
        bending_xy: Count of bending in the x-y plane (``Iz``).
        bending_xz: Count of bending in the x-z plane (``Iy``).

    """

    axial: int
    torsion: int
    bending_xy: int
    bending_xz: int

    def total(self, components: Collection[str] = COMPONENTS) -> int:
        """Return the sum of the counts of the named components.

        Args:
            components: Subset of :data:`COMPONENTS`.

        Returns:
            The summed count.

        """
        return sum(int(getattr(self, c)) for c in _check_components(components))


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


def _rod_count(omega: float, L: float, stiffness: float, inertia: float) -> int:
    x = omega * L * math.sqrt(inertia / stiffness) / math.pi
    return max(math.ceil(x) - 1, 0)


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


def _euler_bending_count(omega: float, L: float, EI: float, rhoA: float) -> int:
    x = L * (rhoA * omega**2 / EI) ** 0.25
    i = math.floor(x / math.pi)
    s = 1.0 if _euler_functions(x)[0] >= 0.0 else -1.0
    return int(i - (1.0 - (-1.0) ** i * s) / 2.0)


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


def _timoshenko_bending_count(
    omega: float, L: float, EI: float, kGA: float, rhoA: float, rhoI: float
) -> int:
    def lower_bound(ell: float) -> float:
        q = ell / math.pi
        return min(EI / (2.0 * rhoA * q**4 + rhoI * q**2), kGA / (2.0 * rhoA * q**2))

    w2 = omega * omega
    n = 1
    while lower_bound(L / n) <= w2 * (1.0 + 1e-9):
        n += 1
    if n == 1:
        return 0
    piece = _timoshenko_bending(omega, L / n, EI, kGA, rhoA, rhoI)
    size = 2 * (n - 1)
    k = np.zeros((size, size))
    for e in range(n):
        dofs = [2 * e - 2, 2 * e - 1, 2 * e, 2 * e + 1]
        keep = [i for i, g in enumerate(dofs) if 0 <= g < size]
        idx = [dofs[i] for i in keep]
        k[np.ix_(idx, idx)] += piece[np.ix_(keep, keep)]
    return negative_eigenvalue_count(k)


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


def clamped_clamped_counts(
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
) -> MemberCounts:
    """Count the member's clamped-clamped natural frequencies strictly below ``omega``.

    Arguments are those of :func:`dynamic_stiffness`.

    Returns:
        The count of each component.

    """
    _check_member(
        omega, {"L": L, "A": A, "Iy": Iy, "Iz": Iz, "J": J, "E": E, "G": G, "rho": rho}
    )
    ky_, kz_ = _shear_factors(timoshenko, ky, kz)
    if timoshenko:
        b_xy = _timoshenko_bending_count(omega, L, E * Iz, ky_ * G * A, rho * A, rho * Iz)
        b_xz = _timoshenko_bending_count(omega, L, E * Iy, kz_ * G * A, rho * A, rho * Iy)
    else:
        b_xy = _euler_bending_count(omega, L, E * Iz, rho * A)
        b_xz = _euler_bending_count(omega, L, E * Iy, rho * A)
    return MemberCounts(
        axial=_rod_count(omega, L, E * A, rho * A),
        torsion=_rod_count(omega, L, G * J, rho * (Iy + Iz)),
        bending_xy=b_xy,
        bending_xz=b_xz,
    )


def clamped_clamped_count(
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
    components: Collection[str] = COMPONENTS,
) -> int:
    """Return ``J0``: the member's clamped-clamped natural frequencies below ``omega``.

    Args:
        omega: Circular frequency [rad/s].
        L: Length [m].
        A: Area [m^2].
        Iy: Second moment about local y [m^4].
        Iz: Second moment about local z [m^4].
        J: Torsion constant [m^4].
        E: Young's modulus [Pa].
        G: Shear modulus [Pa].
        rho: Density [kg/m^3].
        ky: Shear coefficient along y (Timoshenko only) [-].
        kz: Shear coefficient along z (Timoshenko only) [-].
        timoshenko: Timoshenko bending (see :func:`dynamic_stiffness`).
        components: Which uncoupled parts to count (subset of :data:`COMPONENTS`); e.g.
            ``("axial", "bending_xy")`` for an in-plane analysis that keeps only
            ``ux, uy, rz``.

    Returns:
        The number of clamped-clamped natural frequencies strictly below ``omega``.

    """
    counts = clamped_clamped_counts(omega, L, A, Iy, Iz, J, E, G, rho, ky, kz, timoshenko)
    return counts.total(components)


# --------------------------------------------------------------------------- Wittrick-Williams


def negative_eigenvalue_count(K: np.ndarray) -> int:
    """Count the negative eigenvalues of a symmetric matrix (Sylvester inertia).

    Uses the Bunch-Kaufman LDL^T factorisation (``scipy.linalg.ldl``); ``D`` has 1x1 and 2x2
    blocks, a 2x2 block contributing one negative eigenvalue if its determinant is negative and
    two if its determinant is positive and its trace negative.

    Args:
        K: (n, n) symmetric real matrix.

    Returns:
        The count of strictly negative eigenvalues.

    Raises:
        AnalysisError: The matrix has non-finite entries.

    """
    k = np.asarray(K, dtype=float)
    if k.size == 0:
        return 0
    if not np.all(np.isfinite(k)):
        raise AnalysisError("dynamic stiffness: matrix has non-finite entries")
    _, d, _ = scipy.linalg.ldl(k, lower=True)
    n = d.shape[0]
    count = 0
    i = 0
    while i < n:
        if i + 1 < n and d[i + 1, i] != 0.0:
            a, b, c = d[i, i], d[i + 1, i], d[i + 1, i + 1]
            det = a * c - b * b
            if det < 0.0:
                count += 1
            elif a + c < 0.0:
                count += 2
            i += 2
        else:
            count += int(d[i, i] < 0.0)
            i += 1
    return count


def wittrick_williams(
    assemble_K: Callable[[float], np.ndarray],
    j0_total: Callable[[float], int],
    n_modes: int | None = None,
    omega_max: float | None = None,
    tol: float = 1e-10,
    omega_start: float = 1.0,
    omega_floor: float | None = None,
) -> np.ndarray:
    """Find the natural frequencies of a structure of continuous members, none missed.

    ``J(omega) = j0_total(omega) + s{assemble_K(omega)}`` is the number of natural
    frequencies strictly below ``omega``; each frequency is bracketed and bisected. Repeated
    frequencies are returned repeated. Cost: one assembly and one LDL^T per evaluation, about
    ``log2(1/tol)`` evaluations per frequency.

    Args:
        assemble_K: ``omega [rad/s] -> (n, n)`` symmetric dynamic stiffness of the structure
            with supports and joint constraints already applied.
        j0_total: ``omega -> `` sum over members of their clamped-clamped counts.
        n_modes: Return the first ``n_modes`` frequencies.
        omega_max: Or return every frequency below ``omega_max`` [rad/s].
        tol: Relative tolerance on each frequency.
        omega_start: First trial frequency [rad/s] when searching an upper bracket for
            ``n_modes`` (doubled until enough frequencies are below it).
        omega_floor: Bisection stops below this frequency [rad/s] (default ``1e-6`` times
            the upper bracket): zero-frequency (rigid-body) modes come out as values below
            it. Counts are unreliable anyway below about
            ``sqrt(eps * ||K(0)|| / ||M||)``, where ``omega^2 M`` is lost in the rounding of
            the static stiffness.

    Returns:
        (k,) natural frequencies [Hz], ascending.

    Raises:
        AnalysisError: Neither or both of ``n_modes`` and ``omega_max`` given, or no upper
            bracket found.

    """
    cache: dict[float, int] = {0.0: 0}

    def count(omega: float) -> int:
        if omega not in cache:
            cache[omega] = int(j0_total(omega)) + negative_eigenvalue_count(assemble_K(omega))
        return cache[omega]

    if omega_max is not None and n_modes is None:
        hi = float(omega_max)
        n = count(hi)
    elif n_modes is not None and omega_max is None:
        n = int(n_modes)
        hi = float(omega_start)
        for _ in range(200):
            if count(hi) >= n:
                break
            hi *= 2.0
        else:
            raise AnalysisError(f"wittrick_williams: no upper bound found for {n} modes")
    else:
        raise AnalysisError("wittrick_williams: give exactly one of n_modes and omega_max")
    floor = 1e-6 * hi if omega_floor is None else float(omega_floor)
    freqs = np.empty(n)
    for k in range(1, n + 1):
        up = min(w for w, j in cache.items() if j >= k)
        lo = max(w for w, j in cache.items() if j < k and w < up)  # robust to rounding
        while up - lo > tol * up and up > floor:
            mid = 0.5 * (lo + up)
            if count(mid) >= k:
                up = mid
            else:
                lo = mid
        freqs[k - 1] = 0.5 * (lo + up) / (2.0 * math.pi)
    return freqs


def mode_shape(K: np.ndarray) -> np.ndarray:
    """Return the null vector of a dynamic stiffness evaluated at a natural frequency.

    Args:
        K: (n, n) symmetric dynamic stiffness at (a converged estimate of) a natural
            frequency.

    Returns:
        (n,) unit vector, eigenvector of the eigenvalue of smallest magnitude, largest entry
        positive. For a mode in which every node is still (a member clamped-clamped mode) the
        nodal shape is meaningless; the member's interior carries the motion.

    """
    w, v = np.linalg.eigh(np.asarray(K, dtype=float))
    vec = v[:, int(np.argmin(np.abs(w)))]
    return vec if vec[np.argmax(np.abs(vec))] > 0 else -vec
