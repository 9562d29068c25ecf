"""A small reader of the URDF facts Pinocchio does not keep per link.

Pinocchio merges links joined by fixed joints and keeps no collision primitive sizes
per link; pinflex needs each link's own inertial and collision primitive, and it must
refuse a link with two parents (Pinocchio silently keeps one of them).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError, ModelError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LinkInfo:
    """One URDF link.

    Attributes:
        name: link name.
        mass: mass [kg] (0 without ``<inertial>``).
        com: (3,) centre of mass in the link frame [m].
        inertia: (3, 3) inertia about the centre of mass, link-frame axes [kg m^2].
        collision: first collision primitive as (type, size, origin 4x4), or None;
            type is "cylinder" (size = (radius, length)), "box" (size = (x, y, z)),
            "sphere" (radius,) or "mesh" (()).
    """

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray
    collision: tuple[str, tuple[float, ...], FloatArray] | None


@dataclass(frozen=True)
class JointInfo:
    """One URDF joint: name, type, parent link, child link."""

    name: str
    type: str
    parent: str
    child: str


@dataclass(frozen=True)
class UrdfInfo:
    """Per-link data and the joint list of a URDF file."""

    path: Path
    name: str
    links: dict[str, LinkInfo]
    joints: dict[str, JointInfo]
    root: str


def _floats(text: str | None, n: int, default: float, where: str) -> FloatArray:
    if text is None:
        return np.full(n, default)
    try:
        vals = np.array([float(t) for t in text.split()])
    except ValueError as exc:
        raise InputFileError(f"{where}: {text!r} is not a list of {n} numbers") from exc
    if vals.size != n:
        raise InputFileError(f"{where}: {text!r} is not a list of {n} numbers")
    return vals


def rpy_matrix(rpy: FloatArray) -> FloatArray:
    """Rotation matrix of URDF roll-pitch-yaw angles [rad] (fixed axes x, y, z)."""
    r, p, y = rpy
    cr, sr, cp, sp_, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                               math.cos(y), math.sin(y))
    return np.array([
        [cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
        [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
        [-sp_, cp * sr, cp * cr],
    ])


def _origin(el: ET.Element | None, where: str) -> FloatArray:
    H = np.eye(4)
    if el is None:
        return H
    H[:3, 3] = _floats(el.get("xyz"), 3, 0.0, f"{where} origin xyz")
    H[:3, :3] = rpy_matrix(_floats(el.get("rpy"), 3, 0.0, f"{where} origin rpy"))
    return H


def read_urdf(path: Path) -> UrdfInfo:
    """Read links, inertials, collision primitives and joints of a URDF file.

    Raises:
        InputFileError: the file is missing or is not a URDF.
        ModelError: a link has two parents, a joint names an unknown link, or the tree
            has no single root.
    """
    if not path.is_file():
        raise InputFileError(f"{path}: URDF file not found")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputFileError(f"{path}: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise InputFileError(f"{path}: the root element is <{root.tag}>, not <robot>")
    links: dict[str, LinkInfo] = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        where = f"{path.name}: link {name!r}"
        mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
        inert = el.find("inertial")
        if inert is not None:
            m = inert.find("mass")
            mass = float(m.get("value", "0")) if m is not None else 0.0
            Ho = _origin(inert.find("origin"), where)
            com = Ho[:3, 3]
            ie = inert.find("inertia")
            if ie is not None:
                g = {k: float(ie.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
                Ic = np.array([[g["ixx"], g["ixy"], g["ixz"]],
                               [g["ixy"], g["iyy"], g["iyz"]],
                               [g["ixz"], g["iyz"], g["izz"]]])
                inertia = Ho[:3, :3] @ Ic @ Ho[:3, :3].T
        if mass < 0:
            raise ModelError(f"{where}: negative mass {mass}")
        links[name] = LinkInfo(name, mass, com, inertia, _collision(el, where))
    joints: dict[str, JointInfo] = {}
    parents: dict[str, str] = {}
    for el in root.findall("joint"):
        name = el.get("name", "")
        p, c = el.find("parent"), el.find("child")
        if p is None or c is None:
            raise InputFileError(f"{path.name}: joint {name!r} lacks <parent> or <child>")
        pl, cl = p.get("link", ""), c.get("link", "")
        for lk in (pl, cl):
            if lk not in links:
                raise ModelError(f"{path.name}: joint {name!r} names unknown link {lk!r}")
        if cl in parents:
            raise ModelError(
                f"{path.name}: link {cl!r} has two parents (joints {parents[cl]!r} and {name!r}); "
                f"a URDF is a tree: close the loop in robot.yaml instead"
            )
        parents[cl] = name
        joints[name] = JointInfo(name, el.get("type", ""), pl, cl)
    roots = [n for n in links if n not in parents]
    if len(roots) != 1:
        raise ModelError(f"{path.name}: expected one root link, found {len(roots)}: {roots[:5]}")
    return UrdfInfo(path, root.get("name", path.stem), links, joints, roots[0])


def _collision(el: ET.Element, where: str) -> tuple[str, tuple[float, ...], FloatArray] | None:
    col = el.find("collision")
    if col is None:
        return None
    geo = col.find("geometry")
    if geo is None or len(geo) == 0:
        return None
    g = geo[0]
    H = _origin(col.find("origin"), where)
    if g.tag == "cylinder":
        return "cylinder", (float(g.get("radius", "0")), float(g.get("length", "0"))), H
    if g.tag == "box":
        return "box", tuple(_floats(g.get("size"), 3, 0.0, f"{where} box size")), H
    if g.tag == "sphere":
        return "sphere", (float(g.get("radius", "0")),), H
    return g.tag, (), H
