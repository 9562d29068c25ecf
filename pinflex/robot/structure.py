"""A robot at a configuration turned into its structural model.

From a :class:`~pinflex.robot.robot.Robot` to a :class:`~pinflex.core.structure.Structure`.

The robot is a loaded one; the structure is in world coordinates at that pose. What does
not depend on the pose (rigid groups, compound joints, kinds, stiffness, attachments, the
links' beams in their own frames) is found once (:mod:`pinflex.robot.topology`,
:mod:`pinflex.robot.beams`); per pose, Pinocchio's kinematics gives the points of the
joints and closure frames, the placements of the links and the joint axes:

* a joint's axes are the columns of Pinocchio's joint Jacobian in LOCAL_WORLD_ALIGNED at
  its child-side point;
* a rigid body's parts are its links' inertials at their frames;
* a flexible link's beam, built in its frame, is placed where the frame is.
"""

from __future__ import annotations

import logging
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.inertia import Inertia
from pinflex.core.joints import offset_columns
from pinflex.core.structure import Attachment, Beam, Closure, Joint, RigidBody, Structure
from pinflex.errors import AnalysisError, ModelError
from pinflex.options import Options
from pinflex.robot.beams import LocalBeams, beam_key, local_beam, placed, stacked
from pinflex.robot.kinematics import neutral_data, scratch_data
from pinflex.robot.plan import Plan, plan
from pinflex.robot.robot import Robot
from pinflex.robot.topology import joint_points

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

__all__ = ["Options", "check_elastic", "structure_at"]


def structure_at(robot: Robot, q: FloatArray, opts: Options | None = None) -> Structure:
    """Build the structural model of ``robot`` at configuration ``q``.

    Args:
        robot: the loaded robot.
        q: (nq,) Pinocchio configuration (loops closed).
        opts: overrides of flex.toml.

    Raises:
        ConfigError, ModelError: what cannot be modelled, naming the link or frame.
    """
    opts = opts or Options()
    model = robot.model
    data = scratch_data(robot)
    pin.computeJointJacobians(model, data, q)  # and the forward kinematics
    pin.updateFramePlacements(model, data)
    p = plan(robot, opts)
    P = _points(robot, data, p)
    axes = _axes(data.J, P, p)
    joints = []
    for j in p.joints:  # axes: views of this pose's array; stiffness: read-only, shared
        a, b = j.columns
        joints.append(Joint(j.name, Attachment(j.parent, P[j.origin]),
                            Attachment(j.child, P[j.point]), axes[:, a:b], j.stiffness_array,
                            j.kind, j.actuated, j.members))
    rigid = []
    for body in p.rigid:
        parts = []
        for part in body.parts:
            M = pin.updateFramePlacement(model, data, part.frame)
            R, t = M.rotation, M.translation
            parts.append(Inertia(part.name, part.mass, R @ part.com + t,
                                 R @ part.inertia @ R.T))
        reference = pin.updateFramePlacement(model, data, body.frame).translation.copy()
        rigid.append(RigidBody(body.name, reference, tuple(parts)))
    closures = tuple(Closure(name, Attachment(ba, P[ra]), Attachment(bb, P[rb]), kind)
                     for name, kind, (ba, ra), (bb, rb) in p.closures)
    return Structure(tuple(_beams(robot, data, p, P, opts)), tuple(rigid), tuple(joints),
                     closures, robot.name)


#: Links a "nothing is elastic" message names (the heaviest first).
NAMED_LINKS = 5


def check_elastic(robot: Robot, s: Structure) -> None:
    """Refuse a structure with nothing that deforms, saying what the package lacks.

    The core refuses it too (:meth:`~pinflex.core.structure.Structure.validate`); here
    the message says what the package lacks and where it goes: links made flexible in
    its flex.toml, or a flex.toml at all (a model from another collection, such as
    Gepetto's example-parallel-robots, comes without one), naming the robot's heaviest
    links and its actuators.

    Raises:
        AnalysisError: no beam, and no joint with a stiffness.
    """
    if s.elastic:
        return
    parts = sorted((p for r in s.rigid for p in r.parts), key=lambda p: -p.mass)
    links = ", ".join(p.name for p in parts[:NAMED_LINKS]) + (", ..." if len(parts)
                                                              > NAMED_LINKS else "")
    fx = robot.flex
    if fx.given:
        lack = (f"{fx.source} makes no link flexible and gives no actuator or joint a "
                f"stiffness; add")
    else:
        lack = ("it has no flex.toml, so every link is rigid and no joint has a stiffness; "
                "write one (in the robot's directory, or give it with flex= or --flex) with")
    acts = ", ".join(robot.actuated)
    raise AnalysisError(
        f"robot {robot.name!r}: nothing is elastic: {lack} a [links.NAME] table (section, "
        f"material) per flexible link (its links: {links or 'none'})"
        + (f", or give its actuators a stiffness ({acts})" if acts else "")
    )


def _points(robot: Robot, data: pin.Data, p: Plan) -> FloatArray:
    """(rows, 3) the points of the plan at the pose of ``data`` [m]."""
    P = np.empty((p.rows, 3))
    if p.frames:  # one frame placed: faster than indexing data.oMf
        P[p.frame_rows] = [pin.updateFramePlacement(robot.model, data, f).translation
                           for f in p.frames]
    if p.slides:  # the joint's placement on its parent joint
        oMi = data.oMi.tolist()
        P[p.slide_rows] = [(oMi[parent] * M).translation for parent, M in p.slides]
    return P


def _axes(J: FloatArray, P: FloatArray, p: Plan) -> FloatArray:
    """(6, c) the kept joint columns, world axes, each at its joint's child-side point.

    ``J`` (6, nv) is the world-frame joint Jacobian (velocities at the world origin):
    ``[t + r x d; r]`` per column (:func:`pinflex.core.joints.offset_columns`).
    """
    D = P[p.column_rows]
    D = D * (np.abs(D).sum(axis=1) >= 1e-14)[:, None]  # coincident points (round-off): none
    return offset_columns(J.take(p.columns, 1), D)


def _beams(robot: Robot, data: pin.Data, p: Plan, P: FloatArray, opts: Options) -> list[Beam]:
    """The flexible links' beams placed at the pose (each built once in its frame)."""
    model = robot.model
    key = ("local beams", opts.beam, opts.elements, opts.lumped, opts.reduce_key)
    local = cast("LocalBeams | None", robot.cache.get(key))
    if local is None:
        if opts.reduction is False and opts.reduce is not False:
            log.info("formulation 'condensed': the meshed links are analysed on the full "
                     "mesh (automatic reduction is for the exact formulation)")
        local = robot.cache[key] = stacked(_local_beams(robot, p, opts))
    if not local.beams:
        return []
    Ms = [pin.updateFramePlacement(model, data, fid) for _, fid, _ in p.beams]
    return placed(local, np.array([M.rotation for M in Ms]),
                  np.array([M.translation for M in Ms]))


def _local_beams(robot: Robot, p: Plan, opts: Options) -> list[Beam]:
    """Every flexible link's beam in its own frame.

    Those not yet built are built from the robot at its neutral configuration (its
    attachments there, its size there; :func:`~pinflex.robot.kinematics.neutral_data`),
    not at the pose asked: a link's attachments in its own frame are the same at every
    pose but for rounding, and the pose asked first would set that rounding for every
    pose after it (a five-bar's frequencies at one pose differed by 7e-15 with the pose
    analysed before it, 2026-12-25).
    """
    out = []
    nf = len(robot.model.frames)
    at: tuple[pin.Data, FloatArray, float] | None = None  # the neutral configuration's
    for ln, fid, attached in p.beams:
        if not attached:
            raise ModelError(f"{robot.flex.source}: links.{ln} is not attached to the robot's "
                             f"tree")
        if fid >= nf:
            raise ModelError(f"{robot.urdf.path.name}: link {ln!r} has no frame in the "
                             f"Pinocchio model: its beam cannot be placed")
        local = cast("Beam | None", robot.cache.get(beam_key(ln, opts)))
        if local is None:
            if at is None:
                data = neutral_data(robot)
                at = (data, _points(robot, data, p), joint_points(robot, data)[2])
            data, P, scale = at
            atts = [(label, P[r].copy()) for label, r in p.attachments[ln]]
            local = local_beam(robot, ln, fid, atts, data, opts, scale)
        out.append(local)
    return out
