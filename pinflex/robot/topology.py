"""A robot's structural topology: rigid groups, compound joints, the frames of joints.

* Links joined by fixed joints are one rigid body; the root's group is the ground.
* A chain of moving joints through links with no mass whose joints share one point is
  one compound joint (two revolutes: U, three: S, revolute + prismatic on one axis: C).
* Every URDF joint's Pinocchio frame, the joints that translate, their velocity slices.

What does not change with the pose is found once and kept in ``robot.cache``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.structure import GROUND
from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]

MASSLESS = 1e-12  # [kg]
_KIND = {"revolute": "R", "continuous": "R", "prismatic": "P", "floating": "free",
         "planar": "planar", "fixed": "fixed", "SPHERICAL": "S", "FREEFLYER": "free",
         "PLANAR": "planar", "TRANSLATION": "T"}
# Joint types whose child side moves away from the joint's origin on its parent.
SLIDING = ("prismatic", "floating", "planar", "FREEFLYER", "PLANAR", "TRANSLATION")


@dataclass(frozen=True)
class EffJoint:
    """A structural joint: URDF joints through massless links sharing one point."""

    members: tuple[str, ...]
    parent_link: str
    child_link: str


def flexible_links(robot: Robot) -> set[str]:
    """Names of the flexible links (flex.toml links that are not ``rigid``)."""
    return {n for n, s in robot.flex.links.items() if not s.rigid}


def groups(robot: Robot, flexible: set[str]) -> dict[str, str]:
    """Rigid link -> name of its rigid group (the group's top link); flexible -> itself."""
    info = robot.urdf
    parent_of = {j.child: j for j in info.joints.values()}
    out: dict[str, str] = {}

    def top(link: str) -> str:
        if link in out:
            return out[link]
        j = parent_of.get(link)
        if link in flexible or j is None or j.type != "fixed" or j.parent in flexible:
            out[link] = link
        else:
            out[link] = top(j.parent)
        return out[link]

    for ln in info.links:
        top(ln)
    return out


def link_body(robot: Robot, link: str) -> str:
    """The structural body a URDF link belongs to: its rigid group, itself, or the ground."""
    group = groups(robot, flexible_links(robot))
    g = group[link]
    return GROUND if g == group[robot.urdf.root] else g


def effective_joints(robot: Robot, flexible: set[str], points: dict[str, FloatArray],
                     scale: float) -> list[EffJoint]:
    """The structural joints: URDF joints, chains through massless points merged.

    Args:
        robot: the robot.
        flexible: its flexible links.
        points: (3,) origin of every URDF joint on its parent [m], at some pose.
        scale: the robot's size at that pose [m] (points closer than 1e-9 of it coincide).
    """
    info = robot.urdf
    children: dict[str, list[str]] = {}
    for j in info.joints.values():
        children.setdefault(j.parent, []).append(j.name)
    closure_links = {robot.frame_link[n] for a, b, _ in robot.closures.pairs for n in (a, b)}

    def massless_point(link: str, via: str) -> bool:
        kids = children.get(link, [])
        if (link in flexible or link in closure_links or link == info.root
                or info.links[link].mass > MASSLESS or len(kids) != 1):
            return False
        k = info.joints[kids[0]]
        return (k.type != "fixed" and info.joints[via].type != "fixed"
                and bool(np.linalg.norm(points[k.name] - points[via]) <= 1e-9 * scale))

    absorbed: set[str] = set()
    out = []
    for j in info.joints.values():
        if j.name in absorbed:
            continue
        if info.joints[j.name].type != "fixed":
            pj = next((x for x in info.joints.values() if x.child == j.parent), None)
            if pj is not None and massless_point(j.parent, pj.name):
                continue  # starts inside a chain; handled from the chain's first joint
        members = [j.name]
        child = j.child
        while massless_point(child, members[-1]):
            nxt = children[child][0]
            members.append(nxt)
            absorbed.add(nxt)
            child = info.joints[nxt].child
        out.append(EffJoint(tuple(members), j.parent, child))
    return out


def joint_kind(robot: Robot, members: tuple[str, ...]) -> str:
    """The type label of a joint made of ``members`` (``"R"``, ``"U"``, ``"S"``, ...)."""
    ks = []
    for m in members:
        t = robot.closures.replace.get(m) or robot.urdf.joints[m].type
        ks.append(_KIND.get(t, t))
    if len(ks) == 1:
        return ks[0]
    s = "".join(ks)
    return {"RR": "U", "RRR": "S", "RP": "C", "PR": "C"}.get(s, s)


def joint_frames(robot: Robot) -> tuple[dict[str, int], dict[str, int]]:
    """(body frame id per URDF link (``len(model.frames)`` if none), frame id per joint).

    Raises:
        ModelError: a URDF joint with no Pinocchio frame.
    """
    ids = cast("tuple[dict[str, int], dict[str, int]] | None", robot.cache.get("frame_ids"))
    if ids is None:
        model, info = robot.model, robot.urdf
        body_ids = {ln: int(model.getFrameId(ln, pin.FrameType.BODY)) for ln in info.links}
        joint_ids = {jn: robot.frame_id(jn, f"joint {jn}") for jn in info.joints}
        ids = robot.cache["frame_ids"] = (body_ids, joint_ids)
    return ids


def sliding_joints(robot: Robot) -> list[int]:
    """Pinocchio ids of the joints that translate (their child side leaves the origin)."""
    sliding = cast("list[int] | None", robot.cache.get("sliding"))
    if sliding is None:
        sliding = [robot.joint_id(jn) for jn, ji in robot.urdf.joints.items()
                   if (robot.closures.replace.get(jn) or ji.type) in SLIDING]
        robot.cache["sliding"] = sliding
    return sliding


def joint_points(robot: Robot, data: pin.Data) -> tuple[dict[str, FloatArray],
                                                        dict[str, FloatArray], float]:
    """Every URDF joint's child-side point and origin on its parent [m], and the size.

    ``data`` holds the frame placements of a pose. The origin differs from the point
    only for joints that translate. The size is the extent of the points (>= 1 mm).
    """
    model = robot.model
    _, joint_ids = joint_frames(robot)
    points = {jn: data.oMf[fid].translation.copy() for jn, fid in joint_ids.items()}
    origins = dict(points)
    for jid in sliding_joints(robot):
        origins[model.names[jid]] = (
            data.oMi[model.parents[jid]] * model.jointPlacements[jid]).translation
    allp = np.array(list(points.values()) or [np.zeros(3)])
    scale = max(float(np.linalg.norm(allp.max(0) - allp.min(0))), 1e-3)
    return points, origins, scale


def velocity_slice(robot: Robot, joint: str) -> tuple[int, int]:
    """(first velocity index, number of velocities) of a moving joint (cached)."""
    key = ("velocity slice", joint)
    sl = cast("tuple[int, int] | None", robot.cache.get(key))
    if sl is None:
        jm = robot.model.joints[robot.joint_id(joint)]
        sl = robot.cache[key] = (int(jm.idx_v), int(jm.nv))
    return sl
