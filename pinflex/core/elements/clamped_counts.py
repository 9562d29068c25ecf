"""Clamped-clamped natural-frequency counts ``J0`` of a continuous member (Wittrick-Williams).

The number of natural frequencies below ``omega`` of a member with both ends clamped:
modes the structure's nodes do not see, which the Wittrick-Williams count adds to the
sign count of the assembled dynamic stiffness. Formulas: see
:mod:`pinflex.core.elements.continuous`.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from pinflex.core.elements.continuous import (
    COMPONENTS,
    _check_components,
    _check_member,
    _euler_functions,
    _shear_factors,
    _timoshenko_bending,
)
from pinflex.core.solvers.ww_count import negative_eigenvalue_count

__all__ = ["MemberCounts", "clamped_clamped_count", "clamped_clamped_counts"]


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


def _rod_count(omega: float, L: float, stiffness: float, inertia: float) -> int:
    x = omega * L * math.sqrt(inertia / stiffness) / math.pi
    return max(math.ceil(x) - 1, 0)


def _euler_bending_count(omega: float, L: float, EI: float, rhoA: float) -> int:
    x = L * (rhoA * omega**2 / EI) ** 0.25
    i = math.floor(x / math.pi)
    s = 1.0 if _euler_functions(x)[0] >= 0.0 else -1.0
    return int(i - (1.0 - (-1.0) ** i * s) / 2.0)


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
