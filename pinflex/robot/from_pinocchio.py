"""A :class:`~pinflex.robot.robot.Robot` from the user's Pinocchio objects.

``from_pinocchio(model, constraints, flex=..., actuated=...)``: the model's frames are the
links (BODY frames) and joints; the per-link facts a URDF would give (each link's own
inertia, its collision primitive) are recovered from the model and its GeometryModel;
each loop constraint becomes a pair of operational frames at its two anchor points, so a
closure acts where the constraint does (on a flexible link: a node of the beam there).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pinflex.errors import ConfigError, InputFileError, MissingExtraError, ModelError, choices
from pinflex.io.package import Closures, read_flex
from pinflex.io.urdf import JointInfo, LinkInfo, UrdfInfo
from pinflex.robot.robot import Robot, build_robot

log = logging.getLogger(__name__)

FT = pin.FrameType

# Pinocchio joint model short names -> the joint type names pinflex's structure knows
# (URDF names where URDF has them, robot.yaml's joint_type names otherwise).
_TYPES = {
    "JointModelRX": "revolute", "JointModelRY": "revolute", "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelRUBX": "continuous", "JointModelRUBY": "continuous",
    "JointModelRUBZ": "continuous", "JointModelRevoluteUnboundedUnaligned": "continuous",
    "JointModelPX": "prismatic", "JointModelPY": "prismatic", "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
    "JointModelFreeFlyer": "floating", "JointModelPlanar": "planar",
    "JointModelSpherical": "SPHERICAL", "JointModelSphericalZYX": "SPHERICAL",
    "JointModelTranslation": "TRANSLATION",
}
_SLIDING = {"JointModelHelicalX", "JointModelHelicalY", "JointModelHelicalZ",
            "JointModelHelicalUnaligned"}

Constraint = Any  # pin.RigidConstraintModel | pin.FrameAnchorConstraintModel | ...


def _is_wrapper(obj: Any) -> bool:
    return hasattr(obj, "model") and isinstance(getattr(obj, "model", None), pin.Model)


def from_pinocchio(
    model: Any,
    constraints: Iterable[Constraint] = (),
    flex: str | Path | dict[str, Any] | None = None,
    actuated: Sequence[str | int] | None = None,
    *,
    visual_model: Any = None,
    collision_model: Any = None,
    name: str | None = None,
) -> Robot:
    """A robot from a Pinocchio model and its loop constraints.

    Args:
        model: a ``pin.Model``, or a ``RobotWrapper`` (what example-robot-data's loaders
            return; its visual and collision models are taken unless given). Not modified.
        constraints: loop closures: ``pin.RigidConstraintModel`` (CONTACT_6D weld,
            CONTACT_3D ball), ``pin.FrameAnchorConstraintModel`` (weld),
            ``pin.PointAnchorConstraintModel`` (ball), or ``(frame_a, frame_b, "6d"|"3d")``
            tuples of frame names. Each acts at its anchor point (joint + placement) on
            each side; the side's link is the body of that joint whose frame is at the
            anchor point (the deepest link fixed there), else the joint's own link.
            (The weld constraints Pinocchio's MJCF parser returns are anchored at the
            joint origins of the two bodies, not where MuJoCo puts them: load an MJCF
            file with :func:`pinflex.load`, which reads the ``<equality>`` itself.)
        flex: a flex.toml path or the dict ``tomllib`` gives for one; link names are
            Pinocchio BODY frame names. None: every link rigid.
        actuated: actuated joints (names or ids), locked unless flex gives a stiffness;
            default: the joints listed in flex's ``[actuators]``.
        visual_model: Pinocchio visual GeometryModel (for drawing), or None.
        collision_model: collision GeometryModel (``section = "auto"`` reads its
            cylinders and boxes), or None.
        name: robot name (default: the model's name).

    Returns:
        The :class:`~pinflex.robot.robot.Robot`.

    Raises:
        ConfigError: an unknown constraint kind, joint or frame name.
        ModelError: a model pinflex cannot turn into a structure.
    """
    if _is_wrapper(model):
        visual_model = visual_model if visual_model is not None else model.visual_model
        collision_model = (collision_model if collision_model is not None
                           else model.collision_model)
        model = model.model
    if not isinstance(model, pin.Model):
        raise ConfigError(f"from_pinocchio: model = {type(model).__name__} is not a pin.Model "
                          f"or a RobotWrapper")
    model = pin.Model(model)
    rname = name or model.name or "robot"
    _complete_frames(model)
    fx = read_flex(Path(flex) if isinstance(flex, (str, Path)) else flex)
    pairs = tuple(closure_pairs(model, list(constraints), rname))
    if actuated is None:
        act = tuple(fx.actuators)
    else:
        act = tuple(_joint_name(model, a, rname) for a in actuated)
    info = model_facts(model, rname, collision_model)
    cl = Closures(pairs, act, {}, f"{rname}: constraints")
    return build_robot(rname, info, model, cl, fx, None, visual_model, collision_model)


def _joint_name(model: pin.Model, j: str | int, where: str) -> str:
    if isinstance(j, (int, np.integer)) and not isinstance(j, bool):
        if not 1 <= int(j) < model.njoints:
            raise ConfigError(f"{where}: actuated joint id {j} is not a moving joint "
                              f"(ids 1 to {model.njoints - 1})")
        return str(model.names[int(j)])
    if not isinstance(j, str) or not model.existJointName(j) or j == "universe":
        raise ConfigError(f"{where}: actuated joint {j!r} is not a moving joint of the model "
                          f"{choices(str(j), list(model.names)[1:], 'joints')}")
    return j


def _complete_frames(model: pin.Model) -> None:
    """Give every joint its JOINT frame and a BODY frame (a model built in code may lack them).

    Bodies fixed to the world besides the root (several top-level bodies of an MJCF file)
    get a FIXED_JOINT frame from the root, so that they are part of the ground.
    """
    roots = [fid for fid, f in enumerate(model.frames)
             if f.type == FT.BODY and f.parentJoint == 0 and f.parentFrame == 0]
    for fid in roots[1:]:
        f = model.frames[fid]
        name = f"{f.name}_fixed"
        while model.existFrame(name):
            name += "_"
        new = model.addFrame(pin.Frame(name, 0, roots[0], f.placement, FT.FIXED_JOINT),
                             False)
        f.parentFrame = new
        model.frames[fid] = f
    for jid in range(1, model.njoints):
        name = model.names[jid]
        if not model.existFrame(name, FT.JOINT):
            parent = _body_frame_of_joint(model, model.parents[jid])
            model.addJointFrame(jid, parent if parent is not None else 0)
        jf = model.getFrameId(name, FT.JOINT)
        if _body_frame_of_joint(model, jid) is None:
            model.addBodyFrame(name, jid, pin.SE3.Identity(), int(jf))


def _body_frame_of_joint(model: pin.Model, jid: int) -> int | None:
    """The BODY frame carried directly by joint ``jid`` (the root link for 0), or None."""
    for fid, f in enumerate(model.frames):
        if f.type != FT.BODY or f.parentJoint != jid:
            continue
        pf = model.frames[f.parentFrame]
        if jid == 0 and (f.parentFrame == 0 or pf.type != FT.BODY):
            return fid
        if jid != 0 and pf.type == FT.JOINT and pf.parentJoint == jid:
            return fid
    return None


def _link_of_frame(model: pin.Model, fid: int, root: str) -> str:
    f = model.frames[fid]
    while f.type != FT.BODY and fid != 0:
        fid = int(f.parentFrame)
        f = model.frames[fid]
    return f.name if f.type == FT.BODY else root


def model_facts(model: pin.Model, name: str, collision_model: Any = None) -> UrdfInfo:
    """The per-link facts of a URDF, recovered from a Pinocchio model.

    Each link is a BODY frame. Pinocchio merges links joined by fixed joints into their
    joint's inertia and keeps each merged link's own inertia on its FIXED_JOINT (or
    BODY) frame: a link's own inertia is that, and the link a joint carries directly gets
    the joint's inertia minus those of the links merged into it.

    Args:
        model: the model (with JOINT and BODY frames, see :func:`_complete_frames`).
        name: robot name (messages).
        collision_model: a GeometryModel whose first cylinder or box per link is kept.
    """
    root_fid = _body_frame_of_joint(model, 0)
    root = model.frames[root_fid].name if root_fid is not None else "universe"
    links: dict[str, LinkInfo] = {}
    own: dict[int, pin.Inertia] = {}  # BODY frame -> its own inertia, in the joint frame
    direct = {jid: _body_frame_of_joint(model, jid) for jid in range(model.njoints)}
    is_direct = {bf for bf in direct.values() if bf is not None}
    for fid, f in enumerate(model.frames):
        if f.type != FT.BODY or fid in is_direct:
            continue
        I = f.placement.act(f.inertia)
        pf = model.frames[f.parentFrame]
        if pf.type == FT.FIXED_JOINT and f.parentFrame != 0:
            I = I + pf.placement.act(pf.inertia)
        own[fid] = I
    for jid, bf in direct.items():
        if bf is None:
            continue
        rest = pin.Inertia(model.inertias[jid])
        for fid, I in own.items():
            if model.frames[fid].parentJoint == jid:
                rest = rest - I
        own[bf] = rest
    for fid, I in own.items():
        f = model.frames[fid]
        Il = f.placement.actInv(I)  # in the link's frame
        m = float(Il.mass)
        scale = max(float(model.inertias[f.parentJoint].mass), 1.0)
        if abs(m) <= 1e-12 * scale:
            m = 0.0
        if m < 0.0:
            raise ModelError(f"{name}: link {f.name!r} has a negative mass ({m:.3g} kg) after "
                             f"removing the links merged into its joint")
        com = np.array(Il.lever) if m > 0 else np.zeros(3)
        inertia = np.array(Il.inertia) if m > 0 else np.zeros((3, 3))
        links[f.name] = LinkInfo(f.name, m, com, inertia, None)
    if root not in links:
        links[root] = LinkInfo(root, 0.0, np.zeros(3), np.zeros((3, 3)), None)
    joints: dict[str, JointInfo] = {}
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    for fid, f in enumerate(model.frames):
        if f.type not in (FT.JOINT, FT.FIXED_JOINT) or fid == 0:
            continue
        child = next((g.name for g in model.frames
                      if g.type == FT.BODY and g.parentFrame == fid), None)
        if child is None:
            continue
        parent = _link_of_frame(model, int(f.parentFrame), root)
        lower = upper = None
        if f.type == FT.FIXED_JOINT:
            jtype = "fixed"
        else:
            jm = model.joints[f.parentJoint]
            short = jm.shortname()
            jtype = _TYPES.get(short, "prismatic" if short in _SLIDING else short)
            if jm.nq == 1:
                lo, hi = (float(model.lowerPositionLimit[jm.idx_q]),
                          float(model.upperPositionLimit[jm.idx_q]))
                lower = lo if np.isfinite(lo) and abs(lo) < 1e300 else None
                upper = hi if np.isfinite(hi) and abs(hi) < 1e300 else None
        pf = int(model.getFrameId(parent, FT.BODY)) if model.existFrame(parent, FT.BODY) else 0
        origin = (data.oMf[pf].inverse() * data.oMf[fid]).homogeneous
        joints[f.name] = JointInfo(f.name, jtype, parent, child, origin, None, lower, upper)
    if collision_model is not None:
        links = _with_collisions(model, links, collision_model, root)
    return UrdfInfo(Path(name), name, links, joints, root)


def _with_collisions(model: pin.Model, links: dict[str, LinkInfo], gm: Any, root: str
                     ) -> dict[str, LinkInfo]:
    out = dict(links)
    seen: set[str] = set()
    for go in gm.geometryObjects:
        ln = _link_of_frame(model, int(go.parentFrame), root)
        if ln in seen or ln not in out:
            continue
        seen.add(ln)
        g = go.geometry
        kind = type(g).__name__
        f = model.frames[model.getFrameId(ln, FT.BODY)] if model.existFrame(ln, FT.BODY) \
            else model.frames[0]
        H = (f.placement.inverse() * go.placement).homogeneous
        col: tuple[str, tuple[float, ...], Any]
        if kind == "Cylinder":
            col = ("cylinder", (float(g.radius), 2.0 * float(g.halfLength)), H)
        elif kind == "Box":
            col = ("box", tuple(2.0 * float(v) for v in g.halfSide), H)
        elif kind == "Sphere":
            col = ("sphere", (float(g.radius),), H)
        else:
            col = ("mesh", (), H)
        li = out[ln]
        out[ln] = LinkInfo(li.name, li.mass, li.com, li.inertia, col)
    return out


def _kind(c: Constraint, where: str) -> str:
    if isinstance(c, pin.RigidConstraintModel):
        if c.type == pin.ContactType.CONTACT_6D:
            return "6d"
        if c.type == pin.ContactType.CONTACT_3D:
            return "3d"
        raise ConfigError(f"{where}: contact type {c.type} is unknown; valid: CONTACT_6D "
                          f"(weld), CONTACT_3D (ball)")
    if isinstance(c, pin.FrameAnchorConstraintModel):
        return "6d"
    if isinstance(c, pin.PointAnchorConstraintModel):
        return "3d"
    raise ConfigError(
        f"{where}: {type(c).__name__} is not a loop constraint pinflex reads; valid: "
        f"pin.RigidConstraintModel, pin.FrameAnchorConstraintModel, "
        f"pin.PointAnchorConstraintModel, or (frame_a, frame_b, '6d'|'3d')"
    )


def anchor_link_frame(model: pin.Model, jid: int, placement: pin.SE3) -> int:
    """The BODY frame a constraint anchor (joint ``jid``, ``placement``) belongs to.

    The deepest link carried by that joint whose frame origin is at the anchor point
    (a rigid tool fixed on the end of a flexible link), else the joint's own link.
    """
    p = np.asarray(placement.translation, dtype=float)
    tol = 1e-9 * max(1.0, float(np.linalg.norm(p)))
    best: int | None = None
    for fid, f in enumerate(model.frames):
        if f.type == FT.BODY and f.parentJoint == jid:
            if float(np.linalg.norm(f.placement.translation - p)) <= tol:
                best = fid  # frames come parents first: the last match is the deepest
    if best is None:
        best = _body_frame_of_joint(model, jid)
    return 0 if best is None else best


def add_anchor_frame(model: pin.Model, name: str, link_frame: int, jid: int,
                     placement: pin.SE3) -> str:
    """Add an operational frame ``name`` at ``placement`` of joint ``jid`` on a link."""
    base, k = name, 1
    while model.existFrame(name):
        k += 1
        name = f"{base}_{k}"
    model.addFrame(pin.Frame(name, jid, link_frame, placement, FT.OP_FRAME), False)
    return name


def closure_pairs(model: pin.Model, constraints: list[Constraint], rname: str
                  ) -> list[tuple[str, str, str]]:
    """Closure frame pairs of constraints; adds an operational frame per anchor to ``model``.

    Args:
        model: the model (modified: anchor frames are added).
        constraints: as :func:`from_pinocchio` takes them.
        rname: robot name (messages).

    Returns:
        (frame_a, frame_b, "6d" or "3d") per constraint.
    """
    pairs = []
    for i, c in enumerate(constraints):
        where = f"{rname}: constraints[{i}]"
        if isinstance(c, (tuple, list)):
            if len(c) != 3 or str(c[2]).lower() not in ("6d", "3d"):
                raise ConfigError(f"{where} = {c!r}: give (frame_a, frame_b, '6d' or '3d')")
            pairs.append((str(c[0]), str(c[1]), str(c[2]).lower()))
            continue
        kind = _kind(c, where)
        label = str(getattr(c, "name", "") or f"closure{i + 1}")
        names = []
        for side, (jid, M) in enumerate(((c.joint1_id, c.joint1_placement),
                                         (c.joint2_id, c.joint2_placement))):
            if not 0 <= int(jid) < model.njoints:
                raise ConfigError(f"{where}: joint{side + 1}_id = {jid} is not a joint of the "
                                  f"model")
            lf = anchor_link_frame(model, int(jid), M)
            names.append(add_anchor_frame(model, f"{label}_{side + 1}", lf, int(jid),
                                          pin.SE3(M)))
        pairs.append((names[0], names[1], kind))
    return pairs


def load_example_robot(name: str, flex: str | Path | dict[str, Any] | None) -> Robot:
    """An example-robot-data robot by name (``pinflex[robots]``), e.g. ``"ur5"``.

    Raises:
        MissingExtraError: example-robot-data is not installed.
        InputFileError: it has no robot of that name (nor is there a file or a bundled one).
    """
    try:
        import example_robot_data as erd
    except ImportError as exc:
        raise MissingExtraError(
            f"{name}: no such robot directory or URDF file, and no bundled robot of that name; "
            f"example-robot-data robots need: pip install 'pinflex[robots]'"
        ) from exc
    known = _erd_names(erd)
    if known is not None and name not in known:
        raise InputFileError(
            f"{name}: no such robot directory or URDF file, bundled robot or "
            f"example-robot-data robot (e.g. {', '.join(sorted(known)[:8])}, ...)"
        )
    log.info("%s: loaded from example-robot-data", name)
    r = erd.load(name)
    return from_pinocchio(r, (), flex=flex, name=name)


def _erd_names(erd: Any) -> set[str] | None:
    robots = getattr(erd, "ROBOTS", None)
    if robots is None:
        loaders = getattr(erd, "robots_loader", None)
        robots = getattr(loaders, "ROBOTS", None)
    return set(robots) if robots is not None else None
