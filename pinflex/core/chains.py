"""A straight beam chain condensed onto some of its nodes, by flexibilities.

The static (Guyan) block of a meshed link reduced onto its attachment nodes is, in exact
arithmetic, ``Psi^T K Psi`` with ``Psi`` the static modes. In floating point that product
loses digits as the mesh is refined: each element of a nearly rigid motion is strained by
rounding, against stiffness entries that grow as the cube of the element count. Measured on
a 0.4 m aluminium flat bar (10 x 55 mm, Euler elements), the block's error against the one
exact element of the whole length, relative to ``sqrt(K_ii K_jj)``: 6e-11 with 50 elements,
3e-9 with 200, 3e-8 with 400, 1e-6 with 1000. A robot whose first mode leans on a link's
small stiffness next to its large ones (the 3T1R's parallelogram bars) showed that error
times 1e4 in its frequencies.

Here each element's cantilever flexibility is carried rigidly to the far node of its
segment (between two consecutive boundary nodes) and summed: positive terms, nothing
cancels. The segment's stiffness ``P^T F^-1 P``, ``P = [-G_ba, I]``, has the rigid motions
of the segment in its null space by construction. The elements' cantilever stiffnesses are
read from the assembled chain: the block coupling node ``j`` with node ``j - 1`` is element
``j``'s alone, and an element does no work in a rigid motion, so ``K_22 = -K_21 G^-1``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import ModelError

FloatArray = NDArray[np.float64]


_SIX = np.arange(6)


def _offsets(d: FloatArray) -> FloatArray:
    """(k, 6, 6) rigid offset maps ``[[I, -[d]x], [0, I]]`` along the x axis by ``d`` (k,)."""
    G = np.zeros((d.size, 6, 6))
    G[:, _SIX, _SIX] = 1.0
    G[:, 1, 5] = d  # -[d e_x]x: u_y += d r_z, u_z -= d r_y
    G[:, 2, 4] = -d
    return G


def _scaled_solve(A: FloatArray, B: FloatArray) -> FloatArray:
    """``A^-1 B`` for (k, 6, 6) symmetric positive definite ``A``, scaled to unit diagonal.

    A short element's stiffness mixes entries of ``EI/h^3`` and ``EI/h``: scaled, it is
    as well conditioned as the element's shape functions.
    """
    s = 1.0 / np.sqrt(A[:, _SIX, _SIX])
    As = A * s[:, :, None] * s[:, None, :]
    return s[:, :, None] * np.linalg.solve(As, s[:, :, None] * B)


def chain_nodes(dofs: NDArray[np.int64]) -> list[int]:
    """The nodes of a chain's boundary DOFs, which must be whole nodes in increasing order.

    Raises:
        ModelError: DOFs that are not six per node, in order.
    """
    d = np.asarray(dofs, dtype=np.int64)
    nodes = d[::6] // 6
    if d.size % 6 or np.any(d != (6 * nodes[:, None] + _SIX).ravel()) or np.any(
            np.diff(nodes) <= 0):
        raise ModelError(f"a chain's boundary must be whole nodes in increasing order; got "
                         f"DOFs {d.tolist()}")
    return [int(n) for n in nodes]


def chain_condensation(K: Any, lengths: FloatArray, nodes: list[int]) -> FloatArray:
    """The exact static condensation of a straight beam chain onto some of its nodes.

    Args:
        K: (6m, 6m) stiffness of a chain of two-node elements along its local x axis
            (dense, or scipy.sparse).
        lengths: (m - 1,) the elements' lengths [m], as ``K`` was built from them (the
            rigid offsets must be the elements' own).
        nodes: (nb,) the nodes kept, increasing.

    Returns:
        (6 nb, 6 nb) the condensed stiffness, DOFs in the order of ``nodes``. Parts beyond
        the first and the last node kept (free overhangs) add no stiffness.
    """
    h = np.asarray(lengths, dtype=float)
    x = np.concatenate([[0.0], np.cumsum(h)])
    m = x.size
    j = np.arange(1, m)
    rows = np.broadcast_to((6 * j)[:, None, None] + _SIX[None, :, None], (m - 1, 6, 6))
    cols = np.broadcast_to((6 * j - 6)[:, None, None] + _SIX[None, None, :], (m - 1, 6, 6))
    K21 = np.asarray(K[rows.ravel(), cols.ravel()], dtype=float).reshape(m - 1, 6, 6)
    k = -K21 @ _offsets(-h)  # each element's stiffness with its first node fixed
    k = 0.5 * (k + np.transpose(k, (0, 2, 1)))
    nb = len(nodes)
    out = np.zeros((6 * nb, 6 * nb))
    for p in range(nb - 1):
        a, b = nodes[p], nodes[p + 1]
        Gbj = _offsets(x[b] - x[a + 1 : b + 1])  # (elements a+1..b) -> node b
        F = (Gbj @ _scaled_solve(k[a:b], np.transpose(Gbj, (0, 2, 1)))).sum(axis=0)
        F = 0.5 * (F + F.T)
        P = np.hstack([-_offsets(np.array([x[b] - x[a]]))[0], np.eye(6)])
        Ks = P.T @ _scaled_solve(F[None], P[None])[0]
        out[6 * p : 6 * p + 12, 6 * p : 6 * p + 12] += 0.5 * (Ks + Ks.T)
    return out


def boundary_block(K: Any, lengths: FloatArray | None, dofs: NDArray[np.int64]
                   ) -> FloatArray | None:
    """A reduction's boundary block by :func:`chain_condensation`, or None without lengths.

    For the Craig-Bampton reductions (:mod:`pinflex.core.families`,
    :func:`pinflex.core.reduction.craig_bampton`): called once the interior is known to be
    positive definite (its factorisation succeeded), so that a link its boundary does not
    restrain is refused as such.

    Args:
        K: as in :func:`chain_condensation`.
        lengths: as in :func:`chain_condensation`, or None (no chain: no block).
        dofs: (6 nb,) the boundary DOFs, whole nodes in increasing order.
    """
    return None if lengths is None else chain_condensation(K, lengths, chain_nodes(dofs))
