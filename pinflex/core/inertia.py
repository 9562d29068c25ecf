"""Rigid bodies: the 6x6 inertia at the centre of mass (eq. 17) moved to a reference point."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pinflex.core.joints import rigid_offset

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Inertia:
    """Inertia of one rigid part (a URDF link), in world axes.

    Attributes:
        name: the part's name (URDF link name).
        mass: mass [kg].
        com: (3,) centre of mass [m].
        inertia: (3, 3) rotational inertia about the centre of mass [kg m^2], world axes.
    """

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray

    def dyad(self) -> FloatArray:
        """The 6x6 inertia dyad at the centre of mass (eq. 17) [kg, kg m^2]."""
        M = np.zeros((6, 6))
        M[:3, :3] = self.mass * np.eye(3)
        M[3:, 3:] = self.inertia
        return M

    def at(self, point: FloatArray) -> FloatArray:
        """The 6x6 mass matrix for the 6 displacements of the body at ``point`` (3,) [m].

        ``u_com = G u_point`` with ``G`` the rigid offset from ``point`` to the centre of
        mass, hence ``M_point = G^T M_com G``.
        """
        G = rigid_offset(self.com - np.asarray(point, dtype=float))
        return G.T @ self.dyad() @ G
