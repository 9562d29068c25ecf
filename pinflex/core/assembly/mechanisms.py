"""Mechanisms: the zero-stiffness motions, by a rank test on the rigid-link kinematics."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly.tree import TreeBuilder
from pinflex.core.elimination import Elimination, null_space
from pinflex.core.joints import offset_rows
from pinflex.core.structure import Structure

FloatArray = NDArray[np.float64]


def mechanisms(
    s: Structure, builder: TreeBuilder, closure_rows: list[FloatArray], elim: Elimination
) -> tuple[FloatArray, FloatArray, tuple[tuple[int, int], ...]]:
    """Zero-stiffness motions by a rank test on the rigid-link kinematics.

    A motion without strain keeps every beam rigid and every sprung joint still, so the
    strain-free motions are the null space of the closure equations written in the free
    joint coordinates of the rigid-link mechanism. Its dimension does not depend on the
    mesh and needs no threshold on frequencies.

    The rigid-link map ``z = S t`` (t: free joint coordinates) is built from the tree map
    already at hand: beams in tree order, each beam's nodes follow its entry node rigidly,
    whose rows only involve its ancestors'; the closure equations become ``C S``.
    """
    n_z = builder.n_z
    # Free joint coordinates (not sprung), in z order: joint by joint, column by column.
    free_jc = [(ji, c, z0 + i) for ji, j in enumerate(s.joints)
               for i, c in enumerate(builder.theta_z[j.name][0])
               for z0 in (builder.theta_z[j.name][1],) if j.stiffness[c] == 0.0]
    free = [k for _, _, k in free_jc]
    n_t = len(free)
    S = np.zeros((n_z, n_t))
    S[free, np.arange(n_t)] = 1.0
    for j in s.tree_order():
        name = j.child.body
        if name not in builder.beams:
            continue
        b = builder.beams[name]
        e = builder.entry_node[name]
        ke = builder.entry_rows[name] @ S
        for i in range(b.nodes.shape[0]):
            if i != e:
                z0 = builder.node_z[(name, i)]
                S[z0 : z0 + 6] = offset_rows(b.nodes[i] - b.nodes[e], ke)
    free_coords = tuple((ji, int(c)) for ji, c, _ in free_jc)
    C = np.vstack(closure_rows) @ S if closure_rows else np.zeros((0, n_t))
    N = null_space(C, builder.z_scale[free], what="mechanism rank test")
    if N.size == 0:
        return np.zeros((elim.masters.size, 0)), np.zeros((n_t, 0)), free_coords
    z = S @ N
    return z[elim.masters], N, free_coords
