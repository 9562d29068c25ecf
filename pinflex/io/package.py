"""The robot package's side files: ``robot.yaml`` (Extended URDF) and ``flex.toml``.

Names in these files are checked against the URDF by :mod:`pinflex.robot.robot`; here only
their form is checked. Every error names the file and the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pinflex.core.sections import Material, Section, section_from_dict
from pinflex.errors import ConfigError
from pinflex.io.text import parse_toml, parse_yaml
from pinflex.io.text import tomllib as tomllib  # re-exported (callers parse flex dicts with it)

LOCKED = "locked"
#: Largest number of elements per link (and modes) accepted from flex.toml.
MAX_COUNT = 10_000
#: Largest joint stiffness [N/m or N m/rad]; a rigid joint is "locked".
MAX_STIFFNESS = 1e14
#: Largest joint value of a pose [m or rad].
MAX_POSE = 1e4
BEAMS = ("euler", "timoshenko", "continuous", "superelement")
MASS = ("beam", "urdf")
CLOSURE_TYPES = ("6d", "3d")


@dataclass(frozen=True)
class Closures:
    """Loop closures and actuation (Extended-URDF ``robot.yaml``).

    Attributes:
        pairs: (frame_a, frame_b, type) per closure, type "6d" or "3d".
        actuated: names of the actuated joints.
        replace: joint name -> new joint type (e.g. "SPHERICAL").
        source: file it came from (for messages).
    """

    pairs: tuple[tuple[str, str, str], ...] = ()
    actuated: tuple[str, ...] = ()
    replace: dict[str, str] = field(default_factory=dict)
    source: str = "robot.yaml"


@dataclass(frozen=True)
class LinkSpec:
    """A flexible (or explicitly rigid) link of flex.toml.

    Attributes:
        name: link name.
        rigid: True for ``rigid = true``.
        section: the section, or "auto" (from the collision primitive), or None (rigid).
        material: material name.
        beam: element kind.
        elements: elements per link.
        ends: two frame names giving the beam ends, or None.
        mass: "beam" (rho A L) or "urdf" (density scaled to the URDF mass).
        superelement: super-element file spec, or None.
    """

    name: str
    rigid: bool = False
    section: Section | str | None = None
    material: str | None = None
    beam: str | None = None
    elements: int | None = None
    ends: tuple[str, str] | None = None
    mass: str = "beam"
    superelement: Any = None


@dataclass(frozen=True)
class FlexConfig:
    """Contents of flex.toml.

    Attributes:
        materials: name -> material.
        default_material: material used when a link names none.
        beam: default element kind.
        elements: default elements per link.
        links: link name -> spec.
        actuators: joint -> stiffness [N/m or N m/rad] or ``"locked"``; 0 means no
            stiffness (the joint is free). Any moving joint may be listed: it is then
            actuated (held at the pose's value) as well as the ``name_mot`` joints.
        joint_stiffness: passive joint -> stiffness [N/m or N m/rad] or ``"locked"``.
        poses: pose name -> {joint: value [m or rad]}.
        pose: default pose name, or None.
        modes: default number of modes.
        source: file it came from.
        base_dir: directory of flex.toml (for relative paths).
        given: False for a robot without flex.toml (every link rigid, no stiffness).
    """

    materials: dict[str, Material] = field(default_factory=dict)
    default_material: str | None = None
    beam: str = "euler"
    elements: int = 4
    links: dict[str, LinkSpec] = field(default_factory=dict)
    actuators: dict[str, float | str] = field(default_factory=dict)
    joint_stiffness: dict[str, float | str] = field(default_factory=dict)
    poses: dict[str, dict[str, float]] = field(default_factory=dict)
    pose: str | None = None
    modes: int = 10
    source: str = "flex.toml"
    base_dir: Path = Path(".")
    given: bool = False


def read_closures(path: Path | None) -> Closures:
    """Read an Extended-URDF ``robot.yaml``; ``None`` or a missing file means no loops.

    Raises:
        InputFileError: unreadable YAML.
        ConfigError: lists of different lengths, an unknown closure type.
    """
    if path is None:
        return Closures()
    data = parse_yaml(path, "closures file")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping with closed_loop, type, name_mot")
    loops = _list(data, "closed_loop", path)
    types = _list(data, "type", path)
    if any(not isinstance(p, (list, tuple)) or len(p) != 2
           or not all(isinstance(n, str) and n for n in p) for p in loops):
        raise ConfigError(f"{path}: closed_loop must be a list of [frameA, frameB] pairs of "
                          f"frame names")
    if len(types) != len(loops):
        raise ConfigError(
            f"{path}: closed_loop has {len(loops)} pairs but type has {len(types)} entries"
        )
    pairs = []
    for (a, b), t in zip(loops, types, strict=True):
        t = str(t).lower()
        if t not in CLOSURE_TYPES:
            raise ConfigError(
                f"{path}: type {t!r} of closure [{a}, {b}] is unknown; valid: 6d, 3d"
            )
        if a == b:
            raise ConfigError(f"{path}: closure [{a}, {b}] joins frame {a!r} to itself; "
                              f"a closure joins two different frames")
        pairs.append((str(a), str(b), t))
    mot = _list(data, "name_mot", path)
    names = _list(data, "joint_name", path)
    jtypes = _list(data, "joint_type", path)
    for key, vals in (("name_mot", mot), ("joint_name", names), ("joint_type", jtypes)):
        if not all(isinstance(v, str) and v for v in vals):
            raise ConfigError(f"{path}: {key} must be a list of names")
    if len(names) != len(jtypes):
        raise ConfigError(f"{path}: joint_name and joint_type have different lengths")
    return Closures(
        tuple(pairs),
        tuple(str(m) for m in mot),
        {str(n): str(t).upper() for n, t in zip(names, jtypes, strict=True)},
        str(path),
    )


def _list(data: dict[Any, Any], key: str, path: Path) -> list[Any]:
    v = data.get(key)
    if v is None:
        return []
    if not isinstance(v, list):
        raise ConfigError(f"{path}: {key} = {v!r} must be a list")
    return v


def _number(value: Any, where: str, positive: bool = False, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {value!r} is not a number")
    if not math.isfinite(value):
        raise ConfigError(f"{where} = {value!r} must be a finite number")
    if integer and int(value) != value:
        raise ConfigError(f"{where} = {value!r} is not a whole number")
    if positive and value <= 0:
        raise ConfigError(f"{where} = {value!r} must be > 0")
    if value < 0:
        raise ConfigError(f"{where} = {value!r} must be >= 0")
    return float(value)


def _table(data: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise ConfigError(f"{where}: [{key}] must be a table")
    return v


def _choice(value: Any, valid: tuple[str, ...], where: str) -> str:
    if value not in valid:
        raise ConfigError(f"{where} = {value!r} is unknown; valid: {', '.join(valid)}")
    return str(value)


def read_flex(source: Path | dict[str, Any] | None) -> FlexConfig:
    """Read flex.toml (a path, an already-parsed dict, or None for an all-rigid robot).

    Raises:
        InputFileError: missing or unreadable file.
        ConfigError: an invalid key or value, naming it.
    """
    if source is None:
        return FlexConfig()
    if isinstance(source, dict):
        data, name, base = source, "flex", Path(".")
    else:
        data = parse_toml(source, "flex file")
        name, base = str(source), source.parent
    known = {"materials", "defaults", "links", "actuators", "joints", "poses", "analysis"}
    for k in data:
        if k not in known:
            raise ConfigError(f"{name}: unknown table [{k}]; valid: {', '.join(sorted(known))}")
    materials = {}
    for mname, m in _table(data, "materials", name).items():
        w = f"{name}: materials.{mname}"
        if not isinstance(m, dict):
            raise ConfigError(f"{w} must be a table with E, G or nu, rho")
        bad = sorted(set(m) - {"E", "G", "nu", "rho"})
        if bad:
            raise ConfigError(f"{w}: unknown key {bad[0]!r}; valid: E, G, nu, rho")
        for k in ("E", "rho"):
            if k not in m:
                raise ConfigError(f"{w}: missing {k}")
        materials[mname] = Material.make(m["E"], m["rho"], m.get("G"), m.get("nu"), name=w)
    d = _table(data, "defaults", name)
    bad = sorted(set(d) - {"material", "beam", "elements"})
    if bad:
        raise ConfigError(f"{name}: defaults.{bad[0]} is unknown; valid: material, beam, elements")
    default_material = d.get("material")
    if default_material is not None and (not isinstance(default_material, str)
                                         or default_material not in materials):
        raise ConfigError(
            f"{name}: defaults.material = {default_material!r} is not in [materials] "
            f"(defined: {', '.join(materials) or 'none'})"
        )
    beam = _choice(d.get("beam", "euler"), BEAMS, f"{name}: defaults.beam")
    elements = _count(d.get("elements", 4), f"{name}: defaults.elements")
    links = {}
    for lname, spec in _table(data, "links", name).items():
        links[lname] = _link(lname, spec, name, materials, default_material)
    actuators: dict[str, float | str] = {}
    for jn, v in _table(data, "actuators", name).items():
        w = f"{name}: actuators.{jn}"
        if v == LOCKED:
            actuators[jn] = LOCKED
        elif isinstance(v, dict) and set(v) == {"stiffness"}:
            actuators[jn] = _stiffness(v["stiffness"], w + ".stiffness")
        else:
            raise ConfigError(f'{w} = {v!r}: give "locked" or {{ stiffness = K }} '
                              f'[N/m or N m/rad, 0: free]')
    joints: dict[str, float | str] = {}
    for jn, v in _table(data, "joints", name).items():
        w = f"{name}: joints.{jn}"
        if not isinstance(v, dict) or set(v) != {"stiffness"}:
            raise ConfigError(f'{w}: give {{ stiffness = K }} [N/m or N m/rad] or '
                              f'{{ stiffness = "locked" }}')
        joints[jn] = _stiffness(v["stiffness"], w + ".stiffness")
    poses = {}
    for pn, v in _table(data, "poses", name).items():
        if not isinstance(v, dict):
            raise ConfigError(f"{name}: poses.{pn} must be a table of joint = value")
        poses[pn] = {
            jn: _signed(x, f"{name}: poses.{pn}.{jn}") for jn, x in v.items()
        }
    a = _table(data, "analysis", name)
    bad = sorted(set(a) - {"pose", "modes"})
    if bad:
        raise ConfigError(f"{name}: analysis.{bad[0]} is unknown; valid: pose, modes")
    pose = a.get("pose")
    if pose is not None and (not isinstance(pose, str) or pose not in poses):
        raise ConfigError(
            f"{name}: analysis.pose = {pose!r} is not in [poses] "
            f"(defined: {', '.join(poses) or 'none'})"
        )
    modes = _count(a.get("modes", 10), f"{name}: analysis.modes")
    return FlexConfig(materials, default_material, beam, elements, links, actuators, joints,
                      poses, pose, modes, name, base, given=True)


def _signed(x: Any, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ConfigError(f"{where} = {x!r} is not a number [m or rad]")
    if not math.isfinite(x) or abs(x) > MAX_POSE:
        raise ConfigError(f"{where} = {x!r} must be a finite number of at most {MAX_POSE:g} "
                          f"in size [m or rad]")
    return float(x)


def _stiffness(x: Any, where: str) -> float | str:
    """A joint stiffness: a finite number >= 0 [N/m or N m/rad] (0: free) or "locked"."""
    if x == LOCKED:
        return LOCKED
    if (isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)
            or not 0 <= x <= MAX_STIFFNESS):
        raise ConfigError(f'{where} = {x!r} must be a number from 0 (no stiffness: the joint is '
                          f'free) to {MAX_STIFFNESS:g} [N/m or N m/rad], or "locked"')
    return float(x)


def _count(x: Any, where: str) -> int:
    """A whole number in 1..MAX_COUNT."""
    n = int(_number(x, where, True, True))
    if n > MAX_COUNT:
        raise ConfigError(f"{where} = {x!r} is more than {MAX_COUNT}")
    return n


LINK_KEYS = ("rigid", "section", "material", "beam", "elements", "ends", "mass", "superelement")


def _link(
    lname: str, spec: Any, name: str, materials: dict[str, Material], default: str | None
) -> LinkSpec:
    w = f"{name}: links.{lname}"
    if not isinstance(spec, dict):
        raise ConfigError(f"{w} must be a table")
    bad = sorted(set(spec) - set(LINK_KEYS))
    if bad:
        raise ConfigError(f"{w}: unknown key {bad[0]!r}; valid: {', '.join(LINK_KEYS)}")
    rigid = spec.get("rigid", False)
    if not isinstance(rigid, bool):
        raise ConfigError(f"{w}.rigid = {rigid!r} must be true or false")
    if rigid:
        return LinkSpec(lname, rigid=True)
    beam = spec.get("beam")
    if beam is not None:
        _choice(beam, BEAMS, f"{w}.beam")
    sec_spec = spec.get("section")
    section: Section | str | None
    if beam == "superelement":
        section = None
        if "superelement" not in spec:
            raise ConfigError(f'{w}: beam = "superelement" needs superelement = "file"')
    elif sec_spec is None:
        raise ConfigError(f"{w}: a flexible link needs a section (or rigid = true)")
    elif sec_spec == "auto":
        section = "auto"
    elif isinstance(sec_spec, dict):
        section = section_from_dict(sec_spec, f"{w}.section")
    else:
        raise ConfigError(f'{w}.section = {sec_spec!r}: give a table or "auto"')
    mat = spec.get("material", default)
    if mat is not None and not isinstance(mat, str):
        raise ConfigError(f"{w}.material = {mat!r} must be a material name of [materials]")
    if mat is None and beam == "superelement":
        pass
    elif mat is None:
        raise ConfigError(f"{w}: no material (set material or defaults.material)")
    if mat is not None and mat not in materials:
        raise ConfigError(
            f"{w}.material = {mat!r} is not in [materials] "
            f"(defined: {', '.join(materials) or 'none'})"
        )
    ends = spec.get("ends")
    if ends is not None:
        if (not isinstance(ends, list) or len(ends) != 2
                or not all(isinstance(e, str) for e in ends)):
            raise ConfigError(f'{w}.ends = {ends!r}: give two frame names ["frameA", "frameB"]')
        ends = (ends[0], ends[1])
    elements = spec.get("elements")
    if elements is not None:
        elements = _count(elements, f"{w}.elements")
    mass = _choice(spec.get("mass", "beam"), MASS, f"{w}.mass")
    se = spec.get("superelement")
    if se is not None and not (
        (isinstance(se, str) and se)
        or (isinstance(se, dict) and {"K", "M"} <= set(se) <= {"K", "M", "K_name", "M_name"}
            and all(isinstance(v, str) and v for v in se.values()))
    ):
        raise ConfigError(f'{w}.superelement = {se!r}: give a file name ("link.npz") or '
                          f'{{ K = "K.mtx", M = "M.mtx" }}')
    return LinkSpec(lname, False, section, mat, beam, elements, ends, mass, se)
