"""Assembly of many poses of one robot at once: the numbers of a map, with a pose axis.

``assemble_many(structures, formulation, plans)`` gives what
``[assemble(s, formulation, plans=plans) for s in structures]`` gives, the same numbers
bit for bit (tests/test_batch.py), with the dense assembly's arithmetic done for all
poses of one plan together: the tree blocks (:func:`~pinflex.core.assembly.tree.tree_blocks`),
the closure rows, the links' rotation to each pose and the projected ``K`` and ``M`` (one
``bincount`` over the poses of one partition, in turns that stay in the caches). What stays
per pose is what depends on the pose's numbers: the plan's checks, the closure
elimination's LAPACK calls (a pivoted QR and a triangular solve,
:func:`~pinflex.core.elimination.eliminate_many`) and the rank test.

The structures that leave the common case are assembled one by one with
:func:`~pinflex.core.assembly.assemble.assemble`: the condensed formulation, a link kept
sparse, a model above :data:`~pinflex.core.storage.DENSE_MAX` coordinates, links whose
local matrices differ from pose to pose.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, MutableMapping, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pinflex.core.assembly.assemble import Assembly, assemble, finish
from pinflex.core.assembly.links import BeamMatrices, beam_axes, rotate_group
from pinflex.core.assembly.plan import AssemblyPlan, cached_plans, check_formulation
from pinflex.core.assembly.points import PoseArrays
from pinflex.core.assembly.tree import TreeBuilder, tree_blocks, z_scales
from pinflex.core.elimination import Elimination, eliminate_many
from pinflex.core.storage import DENSE_MAX
from pinflex.core.structure import Structure

FloatArray = NDArray[np.float64]

__all__ = ["assemble_many"]


def assemble_many(ss: Sequence[Structure], formulation: str = "exact",
                  plans: MutableMapping[Any, Any] | None = None) -> list[Assembly]:
    """:func:`~pinflex.core.assembly.assemble.assemble` of each structure (see module).

    Args:
        ss: the structures, one per pose (of one robot, or not: poses are grouped by
            assembly plan).
        formulation: ``"exact"`` or ``"condensed"``.
        plans: a value-keyed cache of plans (a Robot's ``cache``); None: a plan made here
            for each topology met.

    Returns:
        One :class:`~pinflex.core.assembly.assemble.Assembly` per structure, in order.

    Raises:
        ModelError: as :func:`~pinflex.core.assembly.assemble.assemble` (the first
            structure that fails).
    """
    check_formulation(formulation)
    cache: MutableMapping[Any, Any] = {} if plans is None else plans
    out: list[Assembly | None] = [None] * len(ss)
    groups: dict[tuple[int, tuple[int, ...]], list[int]] = {}
    found = cached_plans(list(ss), formulation, cache)
    for i, (s, (plan, _)) in enumerate(zip(ss, found, strict=True)):
        if plan.condensation is None:
            parts = tuple(len(r.parts) for r in s.rigid)
            groups.setdefault((id(plan), parts), []).append(i)
        else:
            out[i] = assemble(s, formulation, plans=cache)
    for idx in groups.values():
        step = max(1, BATCH_BYTES // _bytes_per_pose(ss[idx[0]], found[idx[0]][0]))
        for at in (idx[k : k + step] for k in range(0, len(idx), step)):
            done = _together([ss[i] for i in at], [found[i] for i in at], formulation)
            for i, a in zip(at, done, strict=True):
                out[i] = a if a is not None else assemble(ss[i], formulation, plans=cache)
    return [a for a in out if a is not None]


BATCH_BYTES = 64 * 2**20
"""Most memory the arrays of poses assembled together take [bytes] (more poses are assembled
in turns): a large model gains nothing from batching, and its poses' dense maps would add up."""


def _bytes_per_pose(s: Structure, plan: AssemblyPlan) -> int:
    """What one pose's arrays take at most: its dense map, K and M, its links' matrices."""
    n_z = plan.tree.n_z
    links = sum(b.size * b.size for b in s.beams)
    return 8 * (plan.layout.n_raw * n_z + 4 * n_z * n_z + 2 * links)


def _together(ss: list[Structure], found: list[tuple[AssemblyPlan, PoseArrays]],
              formulation: str) -> list[Assembly | None]:
    """The assemblies of poses of one plan; None for those to assemble alone."""
    plan = found[0][0]
    poses = [f[1] for f in found]
    stacks = _stacks(ss, plan.projection.rotations)
    if stacks is None:
        return [None] * len(ss)
    prog, layout = plan.tree, plan.layout
    points = np.stack([p.points for p in poses])
    axes = np.stack([p.axes for p in poses])
    length = np.array([plan.table.length(p) for p in poses])
    V = tree_blocks(prog, points, axes)
    zs = z_scales(prog, axes, length)
    C = plan.closures.rows_of(V, points, prog.n_z)
    elims = eliminate_many(C, zs)
    rigid = plan.mechanisms.rigid(C, points, axes, zs)
    out: list[Assembly | None] = [None] * len(ss)
    partitions: dict[bytes, list[int]] = {}
    for k, e in enumerate(elims):
        if e.masters.size <= DENSE_MAX:
            partitions.setdefault(e.slaves.tobytes(), []).append(k)
    stiffness = np.stack([p.stiffness for p in poses])
    for ks in _turns(partitions.values(), plan, elims):
        e0 = elims[ks[0]]
        X = np.stack([elims[k].X for k in ks])
        at = np.array(ks)
        group = [st[at] for st in stacks]
        K, M = plan.projection.generalised_of([ss[k] for k in ks], V[at], group,
                                              stiffness[at], e0, X)
        for n, k in enumerate(ks):
            s = ss[k]
            mats = {}
            for g, idx in zip(group, plan.projection.rotations, strict=True):
                for b, i in enumerate(idx):
                    mats[s.beams[i].name] = BeamMatrices(g[n, 0, b], g[n, 1, b])
            builder = TreeBuilder.of_arrays(s, layout, prog, V[k], zs[k])
            out[k] = finish(s, formulation, plan, poses[k], C[k], builder, elims[k],
                            {b.name: mats[b.name] for b in s.beams}, K[n], M[n], None,
                            float(length[k]), rigid=bool(rigid[k]))
    return out


CACHE_BYTES = 3 * 2**20
"""Most bytes the projected ``K`` and ``M`` of poses projected together take: a partition's
poses are projected in turns of that size (:func:`_turns`). Above the processor's
caches the projection is bound by memory: on the development machine (2 MiB of L2, 32 MiB of
L3 shared with other machines' jobs) the 6-UPS's 32 map poses took 453-572 us a pose at once
and 173-221 us in turns of 4, when each pose also wrote its dense map (the same bits); the
five-bar's gained nothing from turns of fewer than 8 (``benchmarks/HISTORY.md``). Without
the dense maps a 6-UPS pose writes 350 KB: turns of 8."""


def _working_bytes(plan: AssemblyPlan, e: Elimination) -> int:
    """What one pose of a partition writes when projected [bytes].

    Its ``K`` and ``M`` with their slave rows: one buffer.
    """
    n_q, r = e.masters.size, e.slaves.size
    return 8 * (2 * n_q * n_q + 2 * r * plan.tree.n_z)


def _turns(parts: Iterable[list[int]], plan: AssemblyPlan, elims: list[Elimination]
           ) -> Iterator[list[int]]:
    """Each partition's poses in turns of :data:`CACHE_BYTES` (at least one pose a turn)."""
    for part in parts:
        step = max(1, CACHE_BYTES // _working_bytes(plan, elims[part[0]]))
        for k in range(0, len(part), step):
            yield part[k : k + step]


def _stacks(ss: list[Structure], groups: Sequence[tuple[int, ...]]
            ) -> list[FloatArray] | None:
    """Per rotation group, (P, 2, B, n, n) its links' world matrices at every pose.

    None where a group cannot be rotated for all poses at once: a link kept sparse, or
    local matrices that are not the same arrays at every pose.
    """
    out = []
    first = ss[0].beams
    for idx in groups:
        local = []
        for i in idx:
            K, M = first[i].local_K, first[i].local_M
            if K is None or M is None or sp.issparse(K) or sp.issparse(M):
                return None
            for s in ss[1:]:
                b = s.beams[i]
                if not (_same(b.local_K, K) and _same(b.local_M, M)):
                    return None
            local.append((np.asarray(K), np.asarray(M)))
        R = np.array([[beam_axes(s.beams[i]) for i in idx] for s in ss])
        out.append(rotate_group(local, R, first[idx[0]].nodes.shape[0]))
    return out


def _same(a: Any, b: Any) -> bool:
    """True when ``a`` is the array ``b`` (or a view of the same memory, shape and strides)."""
    return a is b or (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                      and a.__array_interface__ == b.__array_interface__)

