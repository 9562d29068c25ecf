"""The pose-independent part of a robot's structure, as rows and columns to read.

The :class:`Plan` of :func:`plan`: the joints (members, kinds, bodies, which velocity
columns are kept and their stiffness), the rigid groups' parts, the closures, which
attachments each flexible link has, and which Pinocchio frames give their points.
:func:`pinflex.robot.structure.structure_at` reads those frames at a pose and places.

Kept in ``robot.cache``, keyed by the joint stiffness options (the only ones it depends
on); the compound joints are found once per Robot (:mod:`pinflex.robot.topology`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.structure import GROUND
from pinflex.errors import ConfigError, ModelError, choices
from pinflex.options import LOCKED, Options
from pinflex.robot.kinematics import neutral_data
from pinflex.robot.robot import Robot
from pinflex.robot.topology import (
    EffJoint,
    effective_joints,
    flexible_links,
    groups,
    joint_frames,
    joint_kind,
    joint_points,
    sliding_joints,
    velocity_slice,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True)
class PlannedJoint:
    """A joint of the structure, its points given by rows of the pose's point table.

    Attributes:
        name: members joined by ``+``.
        parent: parent body. child: child body.
        origin: row of the joint's origin on its parent. point: row of its child side.
        columns: (start, stop) of its kept velocity columns in :attr:`Plan.columns`.
        stiffness: per kept column [N/m or N m/rad].
        kind: type label. actuated: an actuator. members: URDF joint names.
        stiffness_array: ``stiffness`` as a read-only array, which every pose's
            :class:`~pinflex.core.structure.Joint` shares.
    """

    name: str
    parent: str
    child: str
    origin: int
    point: int
    columns: tuple[int, int]
    stiffness: tuple[float, ...]
    kind: str
    actuated: bool
    members: tuple[str, ...]
    stiffness_array: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        k = np.array(self.stiffness, dtype=float)
        k.flags.writeable = False
        object.__setattr__(self, "stiffness_array", k)


@dataclass(frozen=True)
class PlannedPart:
    """A link with mass in a rigid group: its inertial in its own frame ``frame``."""

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray
    frame: int


@dataclass(frozen=True)
class PlannedBody:
    """A rigid group: its reference is the origin of frame ``frame`` (its top link)."""

    name: str
    frame: int
    parts: tuple[PlannedPart, ...]


@dataclass(frozen=True)
class Plan:
    """The pose-independent part of a robot's structure (see the module docstring).

    Attributes:
        rows: number of rows of the point table, the (3,) points read at a pose.
        frames: the frames whose origins are the rows ``frame_rows`` of the table.
        frame_rows: their rows.
        slides: (parent joint id, joint placement) of the sliding joints whose origins
            on their parent are the rows ``slide_rows``.
        slide_rows: their rows.
        columns: (c,) velocity indices of every kept joint column, joint after joint.
        column_rows: (c,) the point-table row each column is shifted to.
        joints: the joints (not those inside a rigid group).
        rigid: the rigid bodies that hang on a joint.
        closures: (name, kind, (body a, row a), (body b, row b)) per loop closure.
        beams: (link, its body frame (``len(model.frames)``: none), whether a joint
            holds it) per flexible link, sorted by name.
        attachments: per flexible link, (label, row) of every point on it, in the order
            joints then closures.
    """

    rows: int
    frames: tuple[int, ...]
    frame_rows: IntArray
    slides: tuple[tuple[int, pin.SE3], ...]
    slide_rows: IntArray
    columns: IntArray
    column_rows: IntArray
    joints: tuple[PlannedJoint, ...]
    rigid: tuple[PlannedBody, ...]
    closures: tuple[tuple[str, str, tuple[str, int], tuple[str, int]], ...]
    beams: tuple[tuple[str, int, bool], ...]
    attachments: dict[str, tuple[tuple[str, int], ...]]


def plan(robot: Robot, opts: Options) -> Plan:
    """The robot's :class:`Plan` for these options (cached).

    The compound joints are found once per Robot, at its neutral configuration
    (:func:`~pinflex.robot.kinematics.neutral_data`), whatever pose is asked first.

    Raises:
        ConfigError, ModelError: what cannot be modelled, naming the link or frame.
    """
    key = ("structure plan", opts.stiffness)
    found = cast("Plan | None", robot.cache.get(key))
    if found is not None:
        return found
    model, fx, info = robot.model, robot.flex, robot.urdf
    body_ids, joint_ids = joint_frames(robot)
    flexible = flexible_links(robot)
    topo = cast("tuple[dict[str, str], list[EffJoint]] | None", robot.cache.get("topology"))
    if topo is None:
        _, origins, scale = joint_points(robot, neutral_data(robot))
        topo = (groups(robot, flexible), effective_joints(robot, flexible, origins, scale))
        robot.cache["topology"] = topo
    group, eff = topo
    ground = group[info.root]

    def body(link: str) -> str:
        g = group[link]
        return GROUND if g == ground else g

    extra = opts.joint_stiffness
    for jn in extra:
        if not model.existJointName(jn):
            raise ConfigError(f"stiffness: {jn!r} is not a moving joint of {info.path.name} "
                              f"{choices(jn, model.names[1:], 'moving joints')}")
    rows: dict[tuple[str, int], int] = {}

    def row(what: str, ident: int) -> int:
        return rows.setdefault((what, ident), len(rows))

    sliding = {model.names[jid]: jid for jid in sliding_joints(robot)}
    columns: list[int] = []
    column_rows: list[int] = []
    joints: list[PlannedJoint] = []
    actuated_joints = set(robot.actuated)
    for e in eff:
        pb, cb = body(e.parent_link), body(e.child_link)
        if pb == cb:
            continue  # fixed joint inside a rigid group
        first = e.members[0]
        origin = (row("slide", sliding[first]) if first in sliding
                  else row("frame", joint_ids[first]))
        point = row("frame", joint_ids[e.members[-1]])  # the child side: axes given there
        start = len(columns)
        stiff: list[float] = []
        actuated = False
        for m in e.members:
            if info.joints[m].type == "fixed":
                continue
            iv, nv = velocity_slice(robot, m)
            if m in actuated_joints:
                actuated = True
                k = extra.get(m, fx.actuators.get(m, LOCKED))  # locked unless given
                if k == LOCKED:
                    continue  # 0 is no stiffness (free), never locked
            else:
                k = extra.get(m, fx.joint_stiffness.get(m, 0.0))
                if k == LOCKED:
                    continue  # a passive joint locked by the caller
            columns += range(iv, iv + nv)
            column_rows += [point] * nv
            stiff += [float(k)] * nv
        kind = joint_kind(robot, e.members)
        if actuated and len(columns) == start:
            kind = "locked " + kind
        joints.append(PlannedJoint("+".join(e.members), pb, cb, origin, point,
                                   (start, len(columns)), tuple(stiff), kind, actuated,
                                   e.members))
    used = {j.child for j in joints}
    rigid = _rigid_bodies(robot, group, ground, flexible, used, body_ids)
    attach: dict[str, list[tuple[str, int]]] = {n: [] for n in flexible}
    for j in joints:
        for b, r in ((j.parent, j.origin), (j.child, j.point)):
            if b in attach:
                attach[b].append((f"joint {j.name}", r))
    closures = []
    for a, b, kind in robot.closures.pairs:
        sides = []
        for n in (a, b):
            bn, r = body(robot.frame_link[n]), row("frame", robot.frame_id(n, "closure"))
            sides.append((bn, r))
            if bn in attach:
                attach[bn].append((f"closure frame {n}", r))
        closures.append((f"[{a}, {b}]", kind, sides[0], sides[1]))
    beams = tuple((ln, body_ids[ln], ln in used) for ln in sorted(flexible))
    frames = [(r, i) for (w, i), r in rows.items() if w == "frame"]
    slides = [(r, i) for (w, i), r in rows.items() if w == "slide"]
    out = Plan(len(rows), tuple(i for _, i in frames),
               np.array([r for r, _ in frames], dtype=np.intp),
               tuple((int(model.parents[i]), model.jointPlacements[i]) for _, i in slides),
               np.array([r for r, _ in slides], dtype=np.intp), np.array(columns, dtype=np.intp),
               np.array(column_rows, dtype=np.intp), tuple(joints), rigid, tuple(closures),
               beams, {k: tuple(v) for k, v in attach.items()})
    robot.cache[key] = out
    return out


def _rigid_bodies(robot: Robot, group: dict[str, str], ground: str, flexible: set[str],
                  used: set[str], body_ids: dict[str, int]) -> tuple[PlannedBody, ...]:
    """The rigid groups that hang on a joint, sorted by name, with their massive links."""
    info = robot.urdf
    nf = len(robot.model.frames)
    in_group: dict[str, list[str]] = {}
    for ln, gg in group.items():
        in_group.setdefault(gg, []).append(ln)
    out = []
    for g in sorted(in_group):
        if g == ground or g in flexible or g not in used:
            continue
        parts = []
        for ln in in_group[g]:
            li = info.links[ln]
            if li.mass <= 0.0:
                continue
            if body_ids[ln] >= nf:  # never drop a mass silently
                raise ModelError(f"{info.path.name}: link {ln!r} carries {li.mass:g} kg but has no "
                                 f"frame in the Pinocchio model: its mass cannot be placed")
            parts.append(PlannedPart(ln, li.mass, li.com, li.inertia, body_ids[ln]))
        if body_ids[g] >= nf:
            raise ModelError(f"{info.path.name}: link {g!r} has no frame in the Pinocchio "
                             f"model: its rigid body cannot be placed")
        out.append(PlannedBody(g, body_ids[g], tuple(parts)))
    return tuple(out)
