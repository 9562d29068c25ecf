"""The ``condensed`` formulation: passive joint coordinates eliminated by strain energy.

The seed paper's eqs. 10-16: every passive joint coordinate adjacent to a flexible link
takes the value that minimises that link's strain energy, ``dV/dtheta = H_i^T f_i = 0``,
where ``f_i`` is the link's elastic force at its node ``i`` on the joint and ``H_i`` the
joint's motion seen at that node. Substituting ``theta = Y u`` (eqs. 11-12) in both the
stiffness and the mass (eqs. 14 and 19) is the same as imposing these equations on the
exact model: they are appended to the loop-closure equations and eliminated with them
(:mod:`pinflex.core.elimination`). This module says which joints; their rows
``H_i^T K_i(rows of node i) x_link`` are made by
:class:`pinflex.core.assembly.constraints.CondensationProgram`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from pinflex.core.structure import Beam, Joint, Structure

FloatArray = NDArray[np.float64]


def condensation_targets(s: Structure) -> list[tuple[Joint, Beam, int]]:
    """Passive joints whose coordinates the ``condensed`` formulation eliminates.

    A free joint (no stiffness, not an actuator) next to a flexible link: its child if
    the child is a beam, else its parent if that is a beam. Joints between two rigid
    bodies keep their coordinates.

    Returns:
        (joint, adjacent beam, node index of that beam at the joint) triples.
    """
    beams = {b.name: b for b in s.beams}
    out = []
    for j in s.joints:
        if not j.free or j.actuated:
            continue
        for att in (j.child, j.parent):
            if att.body in beams:
                b = beams[att.body]
                out.append((j, b, b.nearest_node(att.point)))
                break
    return out
