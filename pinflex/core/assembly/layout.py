"""The raw coordinates of a structure: where each beam node, rigid body and joint is.

Raw ``x``: 6 displacements per beam node and per rigid body, plus the coordinates
``theta`` of every joint. Element matrices live here.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from pinflex.core.structure import Structure


@dataclass(frozen=True)
class Layout:
    """Where each body's and joint's raw coordinates are.

    Attributes:
        beam_offset: raw index of node 0 of each beam (node i at offset + 6 i).
        beam_nodes: number of nodes of each beam.
        beam_size: number of raw coordinates of each beam (6 per node, then a reduced
            link's internal, modal, coordinates).
        rigid_offset: raw index of the 6 displacements of each rigid body.
        joint_offset: raw index of the first coordinate of each joint.
        n_raw: number of raw coordinates.
    """

    beam_offset: dict[str, int]
    beam_nodes: dict[str, int]
    beam_size: dict[str, int]
    rigid_offset: dict[str, int]
    joint_offset: dict[str, int]
    n_raw: int

    @staticmethod
    def of(s: Structure) -> Layout:
        """Lay out the raw coordinates of ``s``: beams, rigid bodies, joints."""
        off = 0
        bo, bn, bs, ro, jo = {}, {}, {}, {}, {}
        for b in s.beams:
            bo[b.name] = off
            bn[b.name] = b.nodes.shape[0]
            bs[b.name] = b.size
            off += b.size
        for r in s.rigid:
            ro[r.name] = off
            off += 6
        for j in s.joints:
            jo[j.name] = off
            off += j.dof
        return Layout(bo, bn, bs, ro, jo, off)

    @cached_property
    def node_rows(self) -> NDArray[np.intp]:
        """(n,) the raw rows but the reduced links' internal (modal) coordinates, ascending.

        Their number does not depend on how many modes a reduced link keeps (found on
        first use; a layout is shared by the poses of one assembly plan).
        """
        keep = np.ones(self.n_raw, dtype=bool)
        for b, off in self.beam_offset.items():
            keep[off + 6 * self.beam_nodes[b] : off + self.beam_size[b]] = False
        rows = np.flatnonzero(keep)
        rows.flags.writeable = False  # shared by every result of the plan
        return rows
