"""The raw coordinates of a structure: where each beam node, rigid body and joint is.

Raw ``x``: 6 displacements per beam node and per rigid body, plus the coordinates
``theta`` of every joint. Element matrices live here.
"""

from __future__ import annotations

from dataclasses import dataclass

from pinflex.core.structure import Structure


@dataclass(frozen=True)
class Layout:
    """Where each body's and joint's raw coordinates are.

    Attributes:
        beam_offset: raw index of node 0 of each beam (node i at offset + 6 i).
        beam_nodes: number of nodes of each beam.
        rigid_offset: raw index of the 6 displacements of each rigid body.
        joint_offset: raw index of the first coordinate of each joint.
        n_raw: number of raw coordinates.
    """

    beam_offset: dict[str, int]
    beam_nodes: dict[str, int]
    rigid_offset: dict[str, int]
    joint_offset: dict[str, int]
    n_raw: int

    @staticmethod
    def of(s: Structure) -> Layout:
        """Lay out the raw coordinates of ``s``: beams, rigid bodies, joints."""
        off = 0
        bo, bn, ro, jo = {}, {}, {}, {}
        for b in s.beams:
            bo[b.name] = off
            bn[b.name] = b.nodes.shape[0]
            off += b.size
        for r in s.rigid:
            ro[r.name] = off
            off += 6
        for j in s.joints:
            jo[j.name] = off
            off += j.dof
        return Layout(bo, bn, ro, jo, off)
