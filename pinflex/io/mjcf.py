"""The few MJCF facts Pinocchio's parser does not carry where pinflex needs them.

Pinocchio reads the kinematic tree, inertials and geometry of an MJCF file; this reader
adds what it moves or drops: each ``<equality>`` ``connect``/``weld`` with its bodies,
``anchor`` and ``relpose`` (Pinocchio anchors a weld at the joint origins of the two
bodies), the joints named by ``<actuator>`` elements, and the placement of the top-level
bodies (which Pinocchio 4.1's parser ignores).
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError, ModelError

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Equality:
    """One loop-closure equality of an MJCF file.

    Attributes:
        kind: "3d" (``connect``) or "6d" (``weld``).
        name: the equality's name, or "" when it has none.
        body1: first body.
        body2: second body, or None for the world.
        anchor: (3,) connect: the point in body1's frame; weld: in body2's frame [m].
        relpose: weld only: (4, 4) pose of body2 in body1's frame, or None (the pose at
            the reference configuration qpos0).
    """

    kind: str
    name: str
    body1: str
    body2: str | None
    anchor: FloatArray
    relpose: FloatArray | None


@dataclass(frozen=True)
class MjcfInfo:
    """What pinflex reads itself from an MJCF file.

    Attributes:
        path: the file.
        name: model name.
        equalities: loop closures in file order.
        actuated: joints named by ``<actuator>`` elements, in file order.
        top_bodies: top-level body name -> (4, 4) its placement in the world.
    """

    path: Path
    name: str
    equalities: tuple[Equality, ...]
    actuated: tuple[str, ...]
    top_bodies: dict[str, FloatArray]


def _floats(text: str | None, n: int, default: tuple[float, ...], where: str) -> FloatArray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        vals = np.array([float(t) for t in text.split()])
    except ValueError as exc:
        raise InputFileError(f"{where}: {text!r} is not a list of {n} numbers") from exc
    if vals.size != n:
        raise InputFileError(f"{where}: {text!r} is not a list of {n} numbers")
    if not np.all(np.isfinite(vals)):
        raise InputFileError(f"{where}: {text!r} is not finite (NaN or inf)")
    return vals


def _unit(v: FloatArray, where: str) -> FloatArray:
    """``v`` normalised (scaled first, so a huge one does not overflow); zero is an error."""
    m = float(np.abs(v).max(initial=0.0))
    if m <= 1e-300:
        raise ModelError(f"{where} {np.asarray(v).tolist()} is zero: it gives no direction")
    u = np.asarray(v, dtype=float) / m
    return u / float(np.linalg.norm(u))


def quat_matrix(q: FloatArray, where: str = "quat") -> FloatArray:
    """Rotation matrix of a MuJoCo quaternion (w, x, y, z), normalised.

    Raises:
        ModelError: a zero quaternion, naming ``where``.
    """
    w, x, y, z = _unit(q, where)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _axis_rot(axis: str, a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _placement(el: ET.Element, radian: bool, seq: str, where: str) -> FloatArray:
    """(4, 4) pose of an element with pos and one of quat / euler / axisangle."""
    H = np.eye(4)
    H[:3, 3] = _floats(el.get("pos"), 3, (0.0, 0.0, 0.0), f"{where} pos")
    unit = 1.0 if radian else math.pi / 180.0
    for bad in ("xyaxes", "zaxis"):
        if el.get(bad) is not None:
            raise ModelError(f"{where}: orientation by {bad!r} is not read by pinflex for a "
                             f"top-level body; use quat or euler, or wrap the robot in a body "
                             f"at the origin")
    if el.get("quat") is not None:
        H[:3, :3] = quat_matrix(_floats(el.get("quat"), 4, (1, 0, 0, 0), f"{where} quat"),
                                f"{where} quat")
    elif el.get("euler") is not None:
        e = _floats(el.get("euler"), 3, (0, 0, 0), f"{where} euler") * unit
        R = np.eye(3)
        for ax, a in zip(seq, e, strict=True):
            r = _axis_rot(ax.lower(), float(a))
            R = R @ r if ax.islower() else r @ R  # lowercase: axes move with the frame
        H[:3, :3] = R
    elif el.get("axisangle") is not None:
        v = _floats(el.get("axisangle"), 4, (0, 0, 1, 0), f"{where} axisangle")
        u = _unit(v[:3], f"{where} axisangle axis")
        ang = float(v[3]) * unit
        K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
        H[:3, :3] = np.eye(3) + math.sin(ang) * K + (1 - math.cos(ang)) * K @ K
    return H


def read_mjcf(path: Path) -> MjcfInfo:
    """Read the equalities, actuators and top-level body placements of an MJCF file.

    Raises:
        InputFileError: not a readable MJCF file.
        ModelError: an equality pinflex cannot model (naming it and the valid ones).
    """
    if not path.is_file():
        raise InputFileError(f"{path}: MJCF file not found")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputFileError(f"{path}: not valid XML ({exc})") from exc
    if root.tag != "mujoco":
        raise InputFileError(f"{path}: the root element is <{root.tag}>, not <mujoco>")
    comp = root.find("compiler")
    radian = comp is not None and comp.get("angle", "degree") == "radian"
    seq = comp.get("eulerseq", "xyz") if comp is not None else "xyz"
    if root.find("include") is not None:
        raise InputFileError(f"{path}: <include> is not read by pinflex: give one file")
    eqs = []
    for eqroot in root.findall("equality"):
        for k, el in enumerate(eqroot):
            tag = el.tag
            name = el.get("name", "")
            where = f"{path.name}: equality <{tag}> {name or f'#{k + 1}'}"
            if el.get("active", "true") == "false":
                log.warning("%s is inactive (active=\"false\"): not a closure", where)
                continue
            if tag not in ("connect", "weld"):
                raise ModelError(f"{where}: only connect (ball) and weld (6d) closures are "
                                 f"modelled")
            if el.get("site1") is not None or el.get("body1") is None:
                raise ModelError(f"{where}: give body1 (and body2) with anchor; site1/site2 "
                                 f"are not read by pinflex")
            b1, b2 = el.get("body1", ""), el.get("body2")
            anchor = _floats(el.get("anchor"), 3, (0.0, 0.0, 0.0), f"{where} anchor")
            rel = None
            if tag == "weld" and el.get("relpose") is not None:
                v = _floats(el.get("relpose"), 7, (0, 0, 0, 1, 0, 0, 0), f"{where} relpose")
                if np.any(v[3:] != 0.0):
                    rel = np.eye(4)
                    rel[:3, :3] = quat_matrix(v[3:], f"{where} relpose quaternion")
                    rel[:3, 3] = v[:3]
            eqs.append(Equality("3d" if tag == "connect" else "6d", name, b1, b2, anchor, rel))
    act = []
    for aroot in root.findall("actuator"):
        for el in aroot:
            j = el.get("joint")
            if j is None:
                log.warning("%s: actuator <%s %s> has no joint=: not an actuated joint",
                            path.name, el.tag, el.get("name", ""))
                continue
            if j not in act:
                act.append(j)
    top: dict[str, FloatArray] = {}
    wb = root.find("worldbody")
    for el in (wb.findall("body") if wb is not None else []):
        where = f"{path.name}: top-level body {el.get('name', '')!r}"
        top[el.get("name", "")] = _placement(el, radian, seq, where)
    return MjcfInfo(path, root.get("model", path.stem), tuple(eqs), tuple(act), top)
