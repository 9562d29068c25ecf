"""The pose-independent part of assembling a structure: an :class:`AssemblyPlan`.

What the topology alone decides (names, the joint tree, closures, beam node counts and
internal coordinates, joint coordinates and which are sprung, the node of each beam a
joint or a closure is attached to) is worked out once from a structure, validated once,
and laid out as index arrays: the z layout and the tree program
(:class:`~pinflex.core.assembly.tree.TreeProgram`), the closure and condensation rows
(:mod:`~pinflex.core.assembly.constraints`), the block projection
(:class:`~pinflex.core.assembly.raw.Projection`) and the rank test's rows
(:class:`~pinflex.core.assembly.mechanisms.MechanismProgram`).

A plan is immutable. Who keeps it between poses is the caller's business
(:func:`plan_for` keeps it in a value-keyed cache such as a Robot's). A structure is
assembled with a plan only if it has the plan's topology (:meth:`AssemblyPlan.check`
compares :func:`topology_key` by value and raises a ModelError naming what differs);
per pose only the numbers that can change with the pose are validated.
"""

from __future__ import annotations

import logging
from collections.abc import MutableMapping
from dataclasses import dataclass
from operator import attrgetter
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.core.assembly.constraints import ClosureProgram, CondensationProgram
from pinflex.core.assembly.layout import Layout
from pinflex.core.assembly.mechanisms import MechanismProgram
from pinflex.core.assembly.points import PointTable, PoseArrays
from pinflex.core.assembly.program import TreeProgram, frozen
from pinflex.core.assembly.raw import Projection
from pinflex.core.condensation import condensation_targets
from pinflex.core.structure import Structure
from pinflex.errors import ModelError

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

FORMULATIONS = ("exact", "condensed")

_BEAM = attrgetter("name", "nodes.shape", "n_internal", "kind", "mass_model")
_JOINT = attrgetter("name", "parent.body", "child.body", "axes.shape", "stiffness.shape",
                    "actuated")
_CLOSURE = attrgetter("name", "kind", "a.body", "b.body")
_PARTS = ("link", "link matrices of", "rigid body", "joint", "closure")


def _shape(a: Any) -> tuple[int, ...] | None:
    return None if a is None else tuple(a.shape)


def topology_key(s: Structure) -> tuple[Any, ...]:
    """What an assembly plan depends on, comparable and hashable by value.

    Names, shapes and the joint tree; not the geometry (the pose) nor the values of the
    joint stiffnesses (only which coordinates are sprung, checked by the plan).
    """
    return (
        tuple(map(_BEAM, s.beams)),
        tuple((_shape(b.local_K), _shape(b.local_M),
               None if b.sections is None else len(b.sections)) for b in s.beams),
        tuple((r.name, bool(r.parts)) for r in s.rigid),
        tuple(map(_JOINT, s.joints)),
        tuple(map(_CLOSURE, s.closures)),
    )


def check_formulation(formulation: str) -> None:
    """Raise a ModelError for an unknown formulation."""
    if formulation not in FORMULATIONS:
        raise ModelError(
            f"formulation {formulation!r} is unknown; valid: {', '.join(FORMULATIONS)}"
        )


@dataclass(frozen=True)
class AssemblyPlan:
    """Everything about assembling a structure that does not depend on its pose.

    Attributes:
        key: :func:`topology_key` of the structure it was made from.
        formulation: ``"exact"`` or ``"condensed"``.
        layout: the raw coordinates.
        table: which row of the gathered points is which.
        picks: (n_picks,) node chosen by each pick of ``table``.
        sprung: (n_theta,) joint coordinates with stiffness (stacked order).
        tree: the z layout and the tree program.
        closures: the loop-closure rows.
        condensation: the ``condensed`` formulation's rows (None for ``exact``).
        projection: the dense block projection.
        mechanisms: the rank test's rows.
        seg: (2, n_seg) point rows of each element of the ``"elements"`` links.
        seg_start: (n_links,) first element of each of those links.
        seg_of: (n_seg,) link of each element.
    """

    key: tuple[Any, ...]
    formulation: str
    layout: Layout
    table: PointTable
    picks: IntArray
    sprung: NDArray[np.bool_]
    tree: TreeProgram
    closures: ClosureProgram
    condensation: CondensationProgram | None
    projection: Projection
    mechanisms: MechanismProgram
    seg: IntArray
    seg_start: IntArray
    seg_of: IntArray

    @staticmethod
    def of(s: Structure, formulation: str = "exact") -> AssemblyPlan:
        """The plan of a structure's topology (validated in full).

        Raises:
            ModelError: invalid structure or formulation.
            AnalysisError: nothing elastic.
        """
        check_formulation(formulation)
        s.validate()
        layout = Layout.of(s)
        table = PointTable.of(s)
        pose = table.gather(s)
        picks = table.picks(pose.points)
        nb = len(s.beams)
        entry = {b.name: int(picks[i]) for i, b in enumerate(s.beams)}
        names = {b.name for b in s.beams}
        it = iter(picks[nb:].tolist())
        port_node = {ji: next(it) for ji, j in enumerate(s.joints) if j.parent.body in names}
        closure_node = {(ci, si): next(it) for ci, c in enumerate(s.closures)
                        for si, att in enumerate((c.a, c.b)) if att.body in names}
        ident = [(att.body, closure_node[(ci, si)]) for ci, c in enumerate(s.closures)
                 for si, att in enumerate((c.a, c.b))
                 if att.body in names and closure_node[(ci, si)] != entry[att.body]]
        sprung = pose.stiffness > 0.0
        tree = TreeProgram.of(s, layout, table, entry, port_node, ident)
        closures = ClosureProgram.of(s, table, tree, closure_node)
        condensation = None
        if formulation == "condensed":
            # condensation_targets' joints and beams, at the nodes this plan picked
            beam_of = {j.name: b.name for j, b, _ in condensation_targets(s)}
            targets = [(ji, beam_of[j.name], entry[j.child.body] if j.child.body ==
                        beam_of[j.name] else port_node[ji])
                       for ji, j in enumerate(s.joints) if j.name in beam_of]
            condensation = CondensationProgram.of(s, tree, targets)
            _warn_modal_condensed(s, {name for _, name, _ in targets})
        seg: list[tuple[int, int]] = []
        seg_start: list[int] = []
        seg_of: list[int] = []
        for bi, b in enumerate(s.beams):
            if b.kind == "elements":
                n0 = int(table.node0[bi])
                seg_start.append(len(seg))
                seg += [(n0 + i, n0 + i + 1) for i in range(b.nodes.shape[0] - 1)]
                seg_of += [len(seg_start) - 1] * (b.nodes.shape[0] - 1)
        return AssemblyPlan(
            key=topology_key(s), formulation=formulation, layout=layout, table=table,
            picks=frozen(picks), sprung=frozen(sprung, None), tree=tree, closures=closures,
            condensation=condensation, projection=Projection.of(s, tree, sprung),
            mechanisms=MechanismProgram.of(s, table, tree, sprung, closures.support),
            seg=frozen(np.array(seg, dtype=np.int64).reshape(-1, 2).T),
            seg_start=frozen(np.array(seg_start, dtype=np.int64)),
            seg_of=frozen(np.array(seg_of, dtype=np.int64)),
        )

    def check(self, s: Structure) -> PoseArrays:
        """Check that ``s`` has this plan's topology, and its per-pose numbers.

        Returns:
            The pose's gathered arrays.

        Raises:
            ModelError: another topology (what differs is named), a negative or
                non-finite joint stiffness, a zero-length beam element.
        """
        key = topology_key(s)
        if key != self.key:
            raise ModelError(f"robot {s.name!r}: the structure does not match its assembly "
                             f"plan: {_difference(key, self.key)}")
        pose = self.table.gather(s)
        self.check_numbers(s, pose)
        k = pose.stiffness
        if not np.array_equal(k > 0.0, self.sprung):
            ji = int(np.searchsorted(self.table.theta0,
                                     np.flatnonzero((k > 0.0) != self.sprung)[0], "right")) - 1
            raise ModelError(f"robot {s.name!r}: joint {s.joints[ji].name!r}: which "
                             f"coordinates have stiffness differs from its assembly plan")
        picks = self.table.picks(pose.points)
        if not np.array_equal(picks, self.picks):
            n = int(np.flatnonzero(picks != self.picks)[0])
            raise ModelError(f"robot {s.name!r}: {self.table.pick_what[n]} is {picks[n]} "
                             f"here, {self.picks[n]} in its assembly plan")
        return pose

    def check_numbers(self, s: Structure, pose: PoseArrays) -> None:
        """Check what ``Structure.validate`` checks that can change with the pose.

        Joint stiffnesses finite and >= 0, no zero-length element in an ``"elements"``
        link (:meth:`~pinflex.core.structure.Structure.validate`).

        Raises:
            ModelError: as ``Structure.validate`` says (its message).
        """
        self.check_numbers_many([s], pose.points, pose.stiffness)

    def check_numbers_many(self, ss: list[Structure], points: FloatArray,
                           stiffness: FloatArray) -> None:
        """:meth:`check_numbers` at poses (points (..., n, 3), stiffness (..., n_theta)).

        Raises:
            ModelError: for the first structure that fails, as :meth:`check_numbers`.
        """
        k = stiffness
        bad = ~(np.isfinite(k) & (k >= 0.0)).all(axis=-1) | self._short_elements(points)
        if bad.any():
            s = ss[int(np.flatnonzero(bad)[0])]
            s.validate()  # raises the precise error
            raise ModelError(f"robot {s.name!r}: invalid joint stiffness or beam element")

    def fits(self, s: Structure, pose: PoseArrays | None = None) -> bool:
        """True when this plan can assemble ``s`` (of its :func:`topology_key`).

        That is, when ``s`` has the plan's sprung coordinates and attachment nodes
        (``pose``: ``s``'s gathered arrays, if at hand).
        """
        pose = self.table.gather(s) if pose is None else pose
        return bool(self.fits_many(pose.points, pose.stiffness))

    def fits_many(self, points: FloatArray, stiffness: FloatArray) -> NDArray[np.bool_]:
        """(...,) :meth:`fits` at poses of this topology, from their gathered arrays."""
        return ((stiffness > 0.0) == self.sprung).all(axis=-1) & (
            self.table.picks_many(points) == self.picks).all(axis=-1)

    def _short_elements(self, points: FloatArray) -> NDArray[np.bool_]:
        """(...,) True where an ``"elements"`` link has an element of (about) zero length."""
        if not self.seg_of.size:
            return np.zeros(points.shape[:-2], dtype=bool)
        seg = np.linalg.norm(points.take(self.seg[1], -2) - points.take(self.seg[0], -2), axis=-1)
        top = np.maximum(np.maximum.reduceat(seg, self.seg_start, axis=-1), 1.0)
        return np.any(seg <= 1e-9 * top.take(self.seg_of, -1), axis=-1)


def _warn_modal_condensed(s: Structure, condensed_on: set[str]) -> None:
    """Say so when a link with modal coordinates carries condensation equations.

    They take the link's elastic force at its joint node from its own stiffness; a
    Craig-Bampton super-element's stiffness leaves out what its fixed-interface modes add
    to that force (its file does not give it). Measured on the five-bar with 8 modes per
    link: the 6th condensed mode 6.9 % off the condensed 20-element mesh, where the exact
    formulation is within 1.2e-5.
    """
    modal = sorted(b.name for b in s.beams if b.name in condensed_on and b.n_internal)
    if modal:
        log.warning(
            "robot %r: condensed formulation on link(s) %s with modal (fixed-interface) "
            "coordinates: their joint coordinates are condensed on the boundary forces of "
            "the reduced stiffness, which leave out what those modes add at the joint; the "
            "answer can differ from the meshed link by percents on the higher modes (use "
            "formulation=\"exact\", or the meshed link)", s.name, ", ".join(modal))


def _difference(key: tuple[Any, ...], plan: tuple[Any, ...]) -> str:
    """The first item that differs between two topology keys, in words."""
    for part, a, b in zip(_PARTS, key, plan, strict=True):
        if a == b:
            continue
        for n, (x, y) in enumerate(zip(a, b, strict=False)):
            if x != y:
                return f"{part} #{n + 1}: {x} here, {y} in the plan"
        return f"{len(a)} {part} entries here, {len(b)} in the plan"
    return "the topology differs"


def cached_plan(s: Structure, formulation: str, cache: MutableMapping[Any, Any]
                ) -> tuple[AssemblyPlan, PoseArrays]:
    """The assembly plan of ``s``'s topology kept in ``cache``, and ``s``'s pose arrays.

    Made once per topology and formulation (a reduced model whose links keep other
    numbers of modes is another topology), then reused for every pose; remade (and kept
    instead) when ``s``'s sprung coordinates or attachment nodes are not the plan's.

    Raises:
        ModelError: invalid structure or formulation.
    """
    key = _cache_key(topology_key(s), formulation)
    plan = cache.get(key)
    if isinstance(plan, AssemblyPlan):
        pose = plan.table.gather(s)
        if plan.fits(s, pose):
            plan.check_numbers(s, pose)
            return plan, pose
    plan = AssemblyPlan.of(s, formulation)
    cache[key] = plan
    return plan, plan.table.gather(s)


def _cache_key(topology: tuple[Any, ...], formulation: str) -> tuple[Any, ...]:
    """Where a plan of this topology and formulation is kept in a cache."""
    return ("assembly plan", topology, formulation)


def cached_plans(ss: list[Structure], formulation: str, cache: MutableMapping[Any, Any]
                 ) -> list[tuple[AssemblyPlan, PoseArrays]]:
    """:func:`cached_plan` of each structure, the checks of poses of one plan made at once.

    Raises:
        ModelError: invalid structure or formulation (the first that is).
    """
    out: list[tuple[AssemblyPlan, PoseArrays] | None] = [None] * len(ss)
    by_key: dict[tuple[Any, ...], list[int]] = {}
    for i, s in enumerate(ss):
        by_key.setdefault(topology_key(s), []).append(i)
    for key, idx in by_key.items():
        plan = cache.get(_cache_key(key, formulation))
        if isinstance(plan, AssemblyPlan):
            poses = [plan.table.gather(ss[i]) for i in idx]
            points = np.stack([p.points for p in poses])
            stiffness = np.stack([p.stiffness for p in poses])
            fit = plan.fits_many(points, stiffness)
            if fit.any():
                at = np.flatnonzero(fit)
                plan.check_numbers_many([ss[idx[k]] for k in at], points[at], stiffness[at])
            for i, p, f in zip(idx, poses, fit, strict=True):
                if f:
                    out[i] = (plan, p)
        for i in idx:  # the plan made (or made again) for these, as cached_plan does
            if out[i] is None:
                out[i] = cached_plan(ss[i], formulation, cache)
    return [o for o in out if o is not None]


def plan_for(s: Structure, formulation: str, cache: MutableMapping[Any, Any]) -> AssemblyPlan:
    """The assembly plan of ``s``'s topology, kept in ``cache`` (see :func:`cached_plan`)."""
    return cached_plan(s, formulation, cache)[0]
