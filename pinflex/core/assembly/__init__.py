"""Assembly of a :class:`~pinflex.core.structure.Structure` into generalised K and M.

By concept:

* :mod:`~pinflex.core.assembly.layout`: the raw coordinates (``Layout``);
* :mod:`~pinflex.core.assembly.tree`: the tree map ``x = T_tree z`` (eqs. 7-8);
* :mod:`~pinflex.core.assembly.links`: link matrices in local axes and their rotation;
* :mod:`~pinflex.core.assembly.raw`: raw (block or COO) assembly;
* :mod:`~pinflex.core.assembly.assemble`: :func:`assemble` and :class:`Assembly`;
* :mod:`~pinflex.core.assembly.mechanisms`: the zero-stiffness motions;
* :mod:`~pinflex.core.assembly.plan`: what the topology alone decides (``AssemblyPlan``),
  made once for many poses; :mod:`~pinflex.core.assembly.points`,
  :mod:`~pinflex.core.assembly.constraints`: the pose's arrays, the closure rows.
"""

from pinflex.core.assembly.assemble import FORMULATIONS, Assembly, assemble, closure_rows
from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.links import (
    BeamMatrices,
    beam_axes,
    beam_matrices,
    local_link_matrices,
    rotate_block,
    straight_link_matrices,
)
from pinflex.core.assembly.plan import AssemblyPlan, plan_for, topology_key
from pinflex.core.assembly.tree import Tree, TreeBuilder
from pinflex.core.condensation import condensation_targets
from pinflex.core.storage import DENSE_MAX, dense

__all__ = [
    "DENSE_MAX", "FORMULATIONS", "Assembly", "AssemblyPlan", "BeamMatrices", "Layout", "Tree",
    "TreeBuilder", "assemble", "beam_axes", "beam_matrices",
    "closure_rows", "condensation_targets", "dense", "local_link_matrices", "plan_for",
    "rotate_block", "straight_link_matrices", "topology_key",
]
