"""An MJCF robot: ``robot.xml`` (+ ``flex.toml``) -> :class:`~pinflex.robot.robot.Robot`.

Pinocchio builds the tree; the closures are the file's ``<equality>`` ``connect`` (ball)
and ``weld`` (6d) elements, placed where MuJoCo places them (connect: ``anchor`` in body1's
frame; weld: body2's frame moved by ``anchor``, body1's side by ``relpose`` or by the
relative pose at qpos0), each side on its own body; the actuated joints are those named by
``<actuator>`` elements. Pinocchio 4.1's parser drops the placement of top-level bodies:
it is put back here for top-level bodies without joints (the usual root body). The parser
reads only the first top-level body: a file with several is refused (wrap the robot in one
root body).
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from pinflex.errors import ConfigError, InputFileError, ModelError
from pinflex.io.mjcf import MjcfInfo, read_mjcf
from pinflex.io.package import Closures, read_flex
from pinflex.robot.from_pinocchio import _complete_frames, add_anchor_frame, model_facts
from pinflex.robot.robot import Robot, build_robot

FT = pin.FrameType
log = logging.getLogger(__name__)


def is_mjcf(p: Path) -> bool:
    """True for an ``.xml`` file, or a directory with robot.xml and no robot.urdf."""
    if p.is_dir():
        return (p / "robot.xml").is_file() and not (p / "robot.urdf").is_file()
    return p.suffix.lower() == ".xml"


def load_mjcf(path: Path, flex: Path | dict[str, Any] | None = None) -> Robot:
    """Load an MJCF robot (a directory with robot.xml [+ flex.toml], or an .xml file).

    Raises:
        PinflexError: a missing or malformed file, an unknown body or joint name.
    """
    if path.is_dir():
        xml, pkg, name = path / "robot.xml", path, path.name
        if flex is None and (path / "flex.toml").is_file():
            flex = path / "flex.toml"
    else:
        xml, pkg, name = path, path.parent, path.stem
    info = read_mjcf(xml)
    try:
        model = pin.buildModelFromMJCF(str(xml))
    except (RuntimeError, ValueError) as exc:
        raise InputFileError(f"{xml}: Pinocchio cannot read it ({exc})") from exc
    lost = [b for b in info.top_bodies if not model.existFrame(b, FT.BODY)]
    if lost:
        raise ModelError(
            f"{xml.name}: top-level body {lost[0]!r} is dropped by Pinocchio's MJCF parser, "
            f"which reads only the first top-level body ({next(iter(info.top_bodies))!r}): "
            f"wrap the robot in one root body"
        )
    _complete_frames(model)
    _place_top_bodies(model, info)
    pairs = _closure_frames(model, info)
    for j in info.actuated:
        if not model.existJointName(j):
            raise ConfigError(f"{xml.name}: <actuator joint={j!r}> is not a joint of the model")
    visual = _geometry(model, xml, pin.GeometryType.VISUAL)
    collision = _geometry(model, xml, pin.GeometryType.COLLISION)
    facts = model_facts(model, name, collision)
    facts = dataclasses.replace(facts, path=xml)
    cl = Closures(tuple(pairs), info.actuated, {}, f"{xml}: <equality>")
    fx = read_flex(flex)
    return build_robot(name, facts, model, cl, fx, pkg, visual, collision)


def _geometry(model: pin.Model, xml: Path, kind: Any) -> Any:
    try:
        return pin.buildGeomFromMJCF(model, str(xml), kind)
    except (RuntimeError, ValueError) as exc:
        log.warning("%s: no %s geometry (%s)", xml.name, kind, exc)
        return None


def _place_top_bodies(model: pin.Model, info: MjcfInfo) -> None:
    """Put back the placement of jointless top-level bodies, which Pinocchio 4.1 ignores.

    (A top-level body with a joint keeps its placement: it is the joint's. The geometry,
    built afterwards from the model's frames, follows.)
    """
    for bname, H in info.top_bodies.items():
        if np.allclose(H, np.eye(4), atol=0.0, rtol=0.0):
            continue
        if not model.existFrame(bname, FT.BODY):
            continue
        fid = model.getFrameId(bname, FT.BODY)
        if model.frames[fid].parentJoint != 0:
            continue
        log.info("%s: top-level body %r placed as the file says (Pinocchio's parser drops it)",
                 info.path.name, bname)
        P = pin.SE3(H[:3, :3], H[:3, 3])
        sub = _subtree(model, fid)
        for f in sorted(sub):
            fr = model.frames[f]
            if fr.parentJoint == 0:
                fr.placement = P * fr.placement
                model.frames[f] = fr
        for jid in range(1, model.njoints):
            if model.parents[jid] == 0 and model.existFrame(model.names[jid], FT.JOINT):
                if model.getFrameId(model.names[jid], FT.JOINT) in sub:
                    model.jointPlacements[jid] = P * model.jointPlacements[jid]


def _subtree(model: pin.Model, fid: int) -> set[int]:
    out = {fid}
    changed = True
    while changed:
        changed = False
        for i, f in enumerate(model.frames):
            if i not in out and int(f.parentFrame) in out and i != 0:
                out.add(i)
                changed = True
    return out


def _closure_frames(model: pin.Model, info: MjcfInfo) -> list[tuple[str, str, str]]:
    data = model.createData()
    refs = model.referenceConfigurations
    q0 = np.array(refs["qpos0"]) if "qpos0" in refs else pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    pairs = []
    for k, e in enumerate(info.equalities):
        where = f"{info.path.name}: equality {e.name or f'#{k + 1}'}"
        f1 = _body_frame(model, e.body1, where)
        f2 = _body_frame(model, e.body2, where) if e.body2 is not None else 0
        B1, B2 = model.frames[f1], model.frames[f2]
        oM1, oM2 = data.oMf[f1], data.oMf[f2]
        A = pin.SE3(np.eye(3), np.asarray(e.anchor, dtype=float))
        if e.kind == "3d":
            pA_1 = B1.placement * A  # on body1, relative to its joint
            oMa = oM1 * A
            pA_2 = data.oMi[B2.parentJoint].actInv(oMa)
        else:
            pA_2 = B2.placement * A
            rel = (pin.SE3(e.relpose[:3, :3], e.relpose[:3, 3]) if e.relpose is not None
                   else oM1.actInv(oM2))
            pA_1 = B1.placement * rel * A
        label = e.name or f"{'connect' if e.kind == '3d' else 'weld'}{k + 1}"
        n1 = add_anchor_frame(model, f"{label}_1", f1, int(B1.parentJoint), pA_1)
        n2 = add_anchor_frame(model, f"{label}_2", f2, int(B2.parentJoint), pA_2)
        pairs.append((n1, n2, e.kind))
    return pairs


def _body_frame(model: pin.Model, body: str, where: str) -> int:
    if not model.existFrame(body, FT.BODY):
        raise ConfigError(f"{where}: body {body!r} is not a body of the model")
    return int(model.getFrameId(body, FT.BODY))
