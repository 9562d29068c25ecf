"""The URDF reader: the facts pinflex reads itself, through yourdfpy, checked before use.

Pinocchio builds the kinematic tree (:mod:`pinflex.robot.robot`); it merges links joined
by fixed joints and keeps no per-link geometry, so pinflex reads each link's inertial,
visuals and collisions, and the joints' types, parents, children, axes and limits here.
yourdfpy parses each ``<link>``, ``<joint>`` and ``<material>`` element; this module
checks every value it will use (finite numbers, positive inertias obeying the triangle
inequality, non-zero axes, known joint types, unique names, a tree with one root) so
that a bad file is one line naming the file, the link or joint and the value, before
Pinocchio's C++ parser sees it. Mesh names are resolved by :mod:`pinflex.io.meshes`,
inside the robot's package and the package paths the user names only. The facts
(:class:`UrdfInfo` and its parts) are defined in :mod:`pinflex.io.urdf_info` and
re-exported here.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError, ModelError
from pinflex.io.meshes import package_roots, resolve_mesh
from pinflex.io.urdf_info import JOINT_TYPES, GeometryInfo, JointInfo, LinkInfo, UrdfInfo
from pinflex.io.urdf_info import rpy_matrix as rpy_matrix  # re-exported for users

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

ZERO_INERTIA = 1e-15  # [kg m^2] all principal moments below this: a point mass
# yourdfpy's element parsers raise these on a malformed value or a missing attribute
_PARSE_ERRORS = (ValueError, TypeError, KeyError, IndexError, AttributeError)


def _finite(value: Any, shape: tuple[int, ...], where: str, what: str) -> FloatArray:
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise InputFileError(f"{where}: {what} has {a.size} values, expected {int(np.prod(shape))}")
    if not np.isfinite(a).all():
        raise InputFileError(
            f"{where}: {what} {np.round(a, 9).tolist()} is not finite (NaN or inf)"
        )
    return a


def _origin(H: Any, where: str) -> FloatArray:
    if H is None:
        return np.eye(4)
    return _finite(H, (4, 4), where, "origin xyz/rpy").copy()


def check_inertia(mass: float, inertia: FloatArray, where: str) -> None:
    """A mass >= 0 and an inertia that a rigid body can have.

    Zero inertia (a point mass: every principal moment below :data:`ZERO_INERTIA`) is
    accepted, and so is a zero principal moment (a slender rod about its axis). A negative
    principal moment is refused: the mass matrix would be indefinite. A tensor that breaks
    the triangle inequality (one moment larger than the sum of the other two, beyond 1e-9
    of the largest) is physically impossible but still positive definite: it is analysed
    as given with a warning naming the link, because CAD exports of real robots carry such
    tensors on small parts (17 of example-robot-data 6.0.0's URDFs) and refusing the whole
    robot would stop the user where a warning tells them what to fix.

    Args:
        mass: [kg], finite.
        inertia: (3, 3) about the centre of mass [kg m^2], finite (the reader checks both
            first).
        where: the file and link, for messages.

    Raises:
        ModelError: naming ``where`` and the values.
    """
    if mass < 0.0:
        raise ModelError(f"{where}: negative mass {mass} [kg]")
    # |I - I^T| <= atol entry by entry: np.allclose(rtol=0) for the finite tensor the
    # reader passes (_finite), without its broadcasting machinery (4.2 against 19.5 us)
    big = float(np.abs(inertia).max())
    if not float(np.abs(inertia - inertia.T).max()) <= 1e-12 * max(1.0, big):
        raise ModelError(f"{where}: inertia is not symmetric")
    ev = np.linalg.eigvalsh(inertia)
    if float(np.abs(ev).max()) <= ZERO_INERTIA:
        return  # a point mass (exported zeros, or round-off like 1e-35)
    tol = 1e-9 * float(np.abs(ev).max())
    if ev[0] < -tol:
        raise ModelError(
            f"{where}: inertia is not positive semi-definite (principal moments "
            f"{np.array2string(ev, precision=4)} [kg m^2])"
        )
    if ev[0] + ev[1] < ev[2] - tol:
        log.warning("%s: inertia breaks the triangle inequality (principal moments %s "
                    "[kg m^2]: %.4g + %.4g < %.4g); analysed as given",
                    where, np.array2string(ev, precision=4), ev[0], ev[1], ev[2])


def _geometry(g: Any, where: str, urdf_path: Path, roots: Sequence[Path],
              colours: dict[str, tuple[float, float, float, float]]) -> GeometryInfo:
    H = _origin(g.origin, where)
    geo = g.geometry
    rgba = None
    mat = getattr(g, "material", None)
    if mat is not None:
        if mat.color is not None:
            rgba = tuple(float(c) for c in _finite(mat.color.rgba, (4,), where, "rgba"))
        elif mat.name in colours:
            rgba = colours[mat.name]
    if geo.box is not None:
        size = tuple(_finite(geo.box.size, (3,), where, "box size"))
        kind = "box"
    elif geo.cylinder is not None:
        size = tuple(_finite([geo.cylinder.radius, geo.cylinder.length], (2,), where,
                             "cylinder radius/length"))
        kind = "cylinder"
    elif geo.sphere is not None:
        size = tuple(_finite([geo.sphere.radius], (1,), where, "sphere radius"))
        kind = "sphere"
    else:
        m = geo.mesh
        s = np.ones(3) if m.scale is None else np.broadcast_to(np.asarray(m.scale, float), (3,))
        size = tuple(_finite(s, (3,), where, "mesh scale"))
        if not all(size):
            raise InputFileError(f"{where}: mesh scale {list(size)} has a zero factor")
        fn = m.filename or ""
        if not fn:
            raise InputFileError(f"{where}: <mesh> without a filename")
        res = resolve_mesh(fn, urdf_path, roots)
        return GeometryInfo("mesh", size, H, fn, res.path, res.reason, rgba)  # type: ignore[arg-type]
    if min(size) <= 0.0:
        raise InputFileError(f"{where}: {kind} size {list(size)} must be > 0 [m]")
    return GeometryInfo(kind, size, H, rgba=rgba)  # type: ignore[arg-type]


_VECTORS = {"xyz": 3, "rpy": 3, "size": 3, "rgba": 4}


def _check_vectors(el: Any, where: str) -> None:
    """Vector attributes (xyz, rpy, size, rgba) of an element and its children: n numbers."""
    for sub in el.iter():
        attrib = sub.attrib
        if not attrib:
            continue
        for key, n in _VECTORS.items():
            text = attrib.get(key)
            if text is None:
                continue
            toks = text.replace(",", " ").split()
            try:
                [float(t) for t in toks]
            except ValueError:
                toks = []
            if len(toks) != n:
                raise InputFileError(
                    f"{where}: <{sub.tag}> {key}={text!r} is not a list of {n} numbers"
                )


def _parse(fn: Any, el: Any, where: str) -> Any:
    _check_vectors(el, where)
    try:
        with np.errstate(invalid="ignore", over="ignore"):
            return fn(el)
    except _PARSE_ERRORS as exc:
        raise InputFileError(f"{where}: malformed ({exc})") from exc


def read_urdf(path: Path, package_dir: Path | None = None,
              package_path: Sequence[str | Path] = ()) -> UrdfInfo:
    """Read and check the links, inertials, geometry and joints of a URDF file.

    Args:
        path: the URDF file.
        package_dir: the robot's package directory (default: the URDF's directory).
        package_path: more package directories meshes may come from (``ROS_PACKAGE_PATH``
            is added).

    Raises:
        InputFileError: the file is missing, is not a URDF, or holds a malformed or
            non-finite value (naming the link or joint).
        ModelError: duplicate names, unknown joint type, zero axis, an impossible
            inertia, a link with two parents, a joint naming an unknown link, or no
            single root.
    """
    from lxml import etree
    from yourdfpy import URDF

    if not path.is_file():
        raise InputFileError(f"{path}: URDF file not found")
    try:
        root = etree.parse(str(path), etree.XMLParser(remove_blank_text=True)).getroot()
    except (etree.XMLSyntaxError, OSError) as exc:
        raise InputFileError(f"{path}: not valid XML ({exc})") from exc
    if root.tag != "robot":
        raise InputFileError(f"{path}: the root element is <{root.tag}>, not <robot>")
    if not root.get("name"):
        raise InputFileError(f"{path}: <robot> has no name attribute (URDF requires one)")
    etree.strip_tags(root, etree.Comment)
    roots = package_roots(package_dir or path.parent, package_path)
    f = path.name
    colours: dict[str, tuple[float, float, float, float]] = {}
    for el in root.findall("material"):
        m = _parse(URDF._parse_material, el, f"{f}: material {el.get('name')!r}")
        if m.name and m.color is not None:
            c = _finite(m.color.rgba, (4,), f"{f}: material {m.name!r}", "rgba")
            colours[m.name] = (float(c[0]), float(c[1]), float(c[2]), float(c[3]))
    links: dict[str, LinkInfo] = {}
    for el in root.findall("link"):
        name = el.get("name")
        where = f"{f}: link {name!r}"
        if not name:
            raise InputFileError(f"{f}: a <link> has no name")
        if name in links:
            raise ModelError(f"{f}: link name {name!r} is used twice")
        lk = _parse(URDF._parse_link, el, where)
        links[name] = _link(lk, where, path, roots, colours)
    joints: dict[str, JointInfo] = {}
    parents: dict[str, str] = {}
    for el in root.findall("joint"):
        name = el.get("name")
        if not name:
            raise InputFileError(f"{f}: a <joint> has no name")
        where = f"{f}: joint {name!r}"
        if name in joints:
            raise ModelError(f"{f}: joint name {name!r} is used twice")
        for tag in ("parent", "child"):
            sub = el.find(tag)
            if sub is None or not sub.get("link"):
                raise InputFileError(f"{where}: no <{tag} link=\"...\"/>")
        if el.get("type") in ("revolute", "prismatic"):
            lim = el.find("limit")
            if lim is None or lim.get("effort") is None or lim.get("velocity") is None:
                raise InputFileError(
                    f"{where}: a {el.get('type')} joint needs <limit effort=.. velocity=.. "
                    f"lower=.. upper=..> (URDF requires effort and velocity)"
                )
        j = _parse(URDF._parse_joint, el, where)
        ji = _joint(j, where)
        for lk in (ji.parent, ji.child):
            if lk not in links:
                raise ModelError(f"{where} names unknown link {lk!r}")
        if ji.child in parents:
            raise ModelError(
                f"{f}: link {ji.child!r} has two parents (joints {parents[ji.child]!r} and "
                f"{name!r}); a URDF is a tree: close the loop in robot.yaml instead"
            )
        parents[ji.child] = name
        joints[name] = ji
    tops = [n for n in links if n not in parents]
    if len(tops) != 1:
        raise ModelError(f"{f}: expected one root link, found {len(tops)}: {tops[:5]}")
    children: dict[str, list[str]] = {}
    for ji in joints.values():
        children.setdefault(ji.parent, []).append(ji.child)
    reached, stack = {tops[0]}, [tops[0]]
    while stack:
        for kid in children.get(stack.pop(), []):
            if kid not in reached:
                reached.add(kid)
                stack.append(kid)
    if len(reached) != len(links):
        cut = next(n for n in links if n not in reached)
        raise ModelError(
            f"{f}: link {cut!r} is not connected to the root {tops[0]!r} (joint "
            f"{parents[cut]!r} closes a cycle); a URDF is a tree: close loops in robot.yaml"
        )
    return UrdfInfo(path, root.get("name") or path.stem, links, joints, tops[0], roots)


def _link(lk: Any, where: str, path: Path, roots: Sequence[Path],
          colours: dict[str, tuple[float, float, float, float]]) -> LinkInfo:
    mass, com, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    if lk.inertial is not None:
        w = f"{where} <inertial>"
        mass = float(_finite(lk.inertial.mass if lk.inertial.mass is not None else 0.0, (),
                             w, "mass"))
        Ho = _origin(lk.inertial.origin, w)
        com = Ho[:3, 3].copy()
        if lk.inertial.inertia is not None:
            Ic = _finite(lk.inertial.inertia, (3, 3), w, "inertia")
            inertia = Ho[:3, :3] @ Ic @ Ho[:3, :3].T
            check_inertia(mass, Ic, w)
        elif mass < 0.0:
            raise ModelError(f"{w}: negative mass {mass} [kg]")
    vis = tuple(_geometry(v, f"{where} <visual>", path, roots, colours) for v in lk.visuals)
    col = tuple(_geometry(c, f"{where} <collision>", path, roots, colours)
                for c in lk.collisions)
    first = None
    if col:
        g = col[0]
        first = (g.kind, () if g.kind == "mesh" else g.size, g.origin)
    return LinkInfo(lk.name, mass, com, inertia, first, vis, col)


def _joint(j: Any, where: str) -> JointInfo:
    if j.type not in JOINT_TYPES:
        raise ModelError(f"{where}: type {j.type!r} is unknown; valid: {', '.join(JOINT_TYPES)}")
    H = _origin(j.origin, where)
    axis = None
    if j.type != "fixed":
        a = _finite(j.axis, (3,), where, "axis xyz")
        m = float(np.abs(a).max())
        u = a / m if m > 0.0 else a  # scaled first: the norm of "1e300 0 0" does not overflow
        n = float(np.linalg.norm(u))
        if m * n <= 1e-12:
            raise ModelError(f"{where}: axis xyz {a.tolist()} is zero (give a direction)")
        axis = u / n
    lo = up = None
    if j.limit is not None and j.type in ("revolute", "prismatic"):
        for v, key in ((j.limit.lower, "lower"), (j.limit.upper, "upper")):
            if v is not None and math.isnan(v):
                raise InputFileError(f"{where}: limit {key} is NaN")
        lo, up = j.limit.lower, j.limit.upper
        if lo is not None and up is not None and lo > up:
            raise ModelError(f"{where}: limit lower {lo} > upper {up}")
    return JointInfo(j.name, j.type, j.parent, j.child, H, axis, lo, up)
