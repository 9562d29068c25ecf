"""Loading a robot package with Pinocchio: URDF + robot.yaml + flex.toml -> :class:`Robot`.

This is the adapter between the user's files and the numerical core: Pinocchio builds the
kinematic tree (frames, joint placements and motion subspaces); :mod:`pinflex.io.urdf` adds
the per-link facts Pinocchio merges away; :mod:`pinflex.io.package` reads the side files.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pinocchio as pin

from pinflex.core.cache import BoundedCache
from pinflex.errors import ConfigError, InputFileError, ModelError, choices
from pinflex.io.package import Closures, FlexConfig, read_closures, read_flex
from pinflex.io.urdf import UrdfInfo
from pinflex.io.urdf_cache import read_urdf_cached
from pinflex.robot.quiet import build_model
from pinflex.robot.sizes import check_links

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Robot:
    """A loaded robot package.

    Attributes:
        name: robot name (the package directory's name, or the URDF's).
        urdf: per-link URDF data.
        model: the Pinocchio model of the kinematic tree.
        closures: loop closures and actuation.
        flex: flex.toml contents.
        frame_link: Pinocchio frame name -> the URDF link it moves with.
        package_dir: directory holding the files (for meshes), or None.
        frame_ids: cache of frame indices by name (filled on use).
        cache: pose-independent results (topology, link-local beams), filled on use,
            keyed by value and bounded (:class:`~pinflex.core.cache.BoundedCache`).
        visual_model: the Pinocchio visual GeometryModel when the robot was built from
            Pinocchio objects (:func:`pinflex.from_pinocchio`), else None.
        collision_model: the matching collision GeometryModel, or None.
    """

    name: str
    urdf: UrdfInfo
    model: pin.Model
    closures: Closures
    flex: FlexConfig
    frame_link: dict[str, str]
    package_dir: Path | None
    frame_ids: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    cache: BoundedCache = field(default_factory=BoundedCache, repr=False, compare=False)
    visual_model: Any = field(default=None, repr=False, compare=False)
    collision_model: Any = field(default=None, repr=False, compare=False)

    @property
    def actuated(self) -> tuple[str, ...]:
        """Names of the actuated joints: robot.yaml's name_mot, then flex.toml's [actuators]."""
        extra = tuple(j for j in self.flex.actuators if j not in self.closures.actuated)
        return self.closures.actuated + extra

    def joint_id(self, name: str) -> int:
        """Pinocchio joint index of a (non-fixed) URDF joint."""
        if not self.model.existJointName(name):
            raise ModelError(f"joint {name!r} is not a moving joint of {self.urdf.path.name} "
                             f"{choices(name, self.model.names[1:], 'moving joints')}")
        return int(self.model.getJointId(name))

    def frame_id(self, name: str, where: str) -> int:
        """Pinocchio frame index of a frame name, preferring a joint over a link of that name.

        Raises:
            ModelError: unknown frame, naming where it was asked for.
        """
        cache = self.frame_ids
        if name in cache:
            return cache[name]
        for ftype in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT, pin.FrameType.BODY,
                      pin.FrameType.OP_FRAME):
            if self.model.existFrame(name, ftype):
                cache[name] = int(self.model.getFrameId(name, ftype))
                return cache[name]
        raise ModelError(f"{where}: frame {name!r} is not in {self.urdf.path.name} "
                         f"{choices(name, sorted(self.frame_link), 'frames include')}")


def _resolve(
    path: Path, closures: Path | None, flex: Path | dict | None
) -> tuple[Path, Path | None, Path | dict | None, str, Path]:
    if path.is_dir():
        urdf = path / "robot.urdf"
        if not urdf.exists():
            cands = sorted(path.glob("*.urdf"))
            if len(cands) != 1:
                raise InputFileError(f"{path}: no robot.urdf in this directory")
            urdf = cands[0]
        if urdf.is_dir():
            raise InputFileError(f"{urdf}: is a directory; expected the URDF file")
        # present but not a file (a directory): read_* say so, never "absent"
        if closures is None and (path / "robot.yaml").exists():
            closures = path / "robot.yaml"
        if flex is None and (path / "flex.toml").exists():
            flex = path / "flex.toml"
        return urdf, closures, flex, path.name, path
    if not path.exists():
        raise InputFileError(f"{path}: no such robot directory or URDF file")
    return path, closures, flex, path.stem, path.parent


def load(
    path: str | Path | Any,
    closures: str | Path | Sequence[Any] | None = None,
    flex: str | Path | dict[str, Any] | None = None,
    package_dir: str | Path | Sequence[str | Path] | None = None,
) -> Robot:
    """Load a robot package.

    Args:
        path: a robot directory (robot.urdf, robot.yaml, flex.toml; or robot.xml and
            flex.toml for MJCF), a URDF or MJCF (``.xml``) file, the name of a bundled
            robot (see :func:`pinflex.bundled_robots`), or, with ``pinflex[robots]``
            installed, the name of an example-robot-data robot (``"ur5"``; a bundled
            name wins). A ``pin.Model`` or ``RobotWrapper`` goes to
            :func:`pinflex.from_pinocchio`.
        closures: robot.yaml path (default: the one in the directory, if any), or a list
            of loop constraints as :func:`pinflex.from_pinocchio` takes them
            (``pin.RigidConstraintModel``, ..., or ``(frame_a, frame_b, "6d"|"3d")``) on the
            URDF's model; the actuated joints are then flex's ``[actuators]``.
        flex: flex.toml path or an equivalent dict (default: the one in the directory).
        package_dir: package directories (one or several) meshes may also be read from,
            besides the robot's own directory and ``ROS_PACKAGE_PATH``.

    Returns:
        The :class:`Robot`.

    Raises:
        PinflexError: a missing file, a malformed file, an unknown name.
    """
    from pinflex.robot.bundled import find_bundled

    given = None if closures is None or isinstance(closures, (str, Path)) else list(closures)
    if not isinstance(path, (str, Path)):
        from pinflex.robot.from_pinocchio import from_pinocchio

        return from_pinocchio(path, given or (), flex=flex)
    p = Path(path)
    if not (p / "robot.urdf").is_file() and not p.is_file():
        b = find_bundled(str(path))  # a bundled robot's name (unless a package is here)
        if b is not None:
            p = b
    from pinflex.robot.from_mjcf import is_mjcf, load_mjcf

    if is_mjcf(p):
        if closures is not None:
            raise ConfigError(f"{p}: an MJCF robot's closures are its <equality> elements; "
                              f"do not give a robot.yaml")
        return load_mjcf(p, Path(flex) if isinstance(flex, (str, Path)) else flex)
    if not p.exists() and not p.suffix and "/" not in str(path) and "\\" not in str(path):
        from pinflex.robot.from_pinocchio import load_example_robot

        return load_example_robot(str(path), flex)
    urdf_path, cl_path, flex_src, name, pkg = _resolve(
        p,
        Path(closures) if isinstance(closures, (str, Path)) and closures else None,
        Path(flex) if isinstance(flex, (str, Path)) else flex,
    )
    extra = ([package_dir] if isinstance(package_dir, (str, Path)) else list(package_dir or []))
    info = read_urdf_cached(urdf_path, pkg, extra)  # on disk between runs (see there)
    check_links(len(info.links), str(urdf_path))  # before Pinocchio allocates the model
    fx = read_flex(flex_src)
    cl = read_closures(cl_path) if given is None else Closures((), tuple(fx.actuators), {},
                                                               f"{urdf_path}: closures")
    model = build_model(urdf_path)
    if cl.replace:
        model = _replace_joints(model, cl.replace, cl.source)
    if given is not None:
        from pinflex.robot.from_pinocchio import closure_pairs

        cl = replace(cl, pairs=tuple(closure_pairs(model, given, name)))
    return build_robot(name, info, model, cl, fx, pkg)


def build_robot(name: str, info: UrdfInfo, model: pin.Model, closures: Closures,
                flex: FlexConfig, package_dir: Path | None, visual_model: Any = None,
                collision_model: Any = None) -> Robot:
    """The one construction of a :class:`Robot` (URDF, MJCF and Pinocchio objects alike).

    Args:
        name: robot name.
        info: the per-link facts (from the URDF file, or recovered from the model).
        model: the Pinocchio model; every closure frame is one of its frames.
        closures: loop closures (pairs of frame names) and actuated joints.
        flex: the flex configuration.
        package_dir: directory of the files (for meshes), or None.
        visual_model: Pinocchio visual GeometryModel, or None.
        collision_model: Pinocchio collision GeometryModel, or None.

    Raises:
        ConfigError, ModelError: a name of the closures or of flex that is not in the model.
    """
    frame_link = _frame_links(model, info)
    robot = Robot(name, info, model, closures, flex, frame_link, package_dir,
                  visual_model=visual_model, collision_model=collision_model)
    _check_names(robot)
    return robot


def _frame_links(model: pin.Model, info: UrdfInfo) -> dict[str, str]:
    """Map every frame to the URDF link it moves with (a joint's frame: its child link)."""
    child_of: dict[int, str] = {}
    for _fid, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            child_of.setdefault(int(f.parentFrame), f.name)
    out: dict[str, str] = {}
    for fid, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            out.setdefault(f.name, f.name)
        elif f.type in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
            if fid in child_of:
                out.setdefault(f.name, child_of[fid])
            elif fid == 0:
                out.setdefault(f.name, info.root)
        else:
            g = f
            while g.type not in (pin.FrameType.BODY,) and g.parentFrame != 0:
                g = model.frames[g.parentFrame]
            out.setdefault(f.name, g.name if g.type == pin.FrameType.BODY else info.root)
    out["universe"] = info.root
    return out


def _check_names(r: Robot) -> None:
    cl, fx = r.closures, r.flex
    for a, b, _ in cl.pairs:
        for n in (a, b):
            r.frame_id(n, f"{cl.source}: closed_loop [{a}, {b}]")
    for m in cl.actuated:
        if not r.model.existJointName(m):
            raise ConfigError(
                f"{cl.source}: name_mot {m!r} is not a moving joint of {r.urdf.path.name} "
                f"{choices(m, r.model.names[1:], 'moving joints')}"
            )
    moving = [n for n in r.model.names[1:]]
    for ln in fx.links:
        if ln not in r.urdf.links:
            raise ConfigError(
                f"{fx.source}: links.{ln}: no link {ln!r} in {r.urdf.path.name} "
                f"{choices(ln, list(r.urdf.links), 'links', shown=10)}"
            )
        if ln == r.urdf.root and not fx.links[ln].rigid:
            raise ConfigError(
                f"{fx.source}: links.{ln} is the root link (the ground): it cannot be flexible"
            )
    for jn in fx.actuators:  # any moving joint may be listed (a serial robot: no robot.yaml)
        if jn not in moving:
            raise ConfigError(
                f"{fx.source}: actuators.{jn}: no moving joint {jn!r} in {r.urdf.path.name} "
                f"(moving joints: {', '.join(moving[:10]) or 'none'})"
            )
    for jn in fx.joint_stiffness:
        if jn not in moving:
            raise ConfigError(
                f"{fx.source}: joints.{jn}: no moving joint {jn!r} in {r.urdf.path.name}"
            )
        if jn in r.actuated:
            raise ConfigError(f"{fx.source}: joints.{jn} is actuated: set it under [actuators]")
    for pn, vals in fx.poses.items():
        for jn in vals:
            if jn not in r.actuated:
                raise ConfigError(
                    f"{fx.source}: poses.{pn}.{jn} is not an actuated joint "
                    f"(name_mot or [actuators]: {', '.join(r.actuated) or 'none'})"
                )


_REPLACEMENTS = {
    "SPHERICAL": pin.JointModelSpherical,
    "FREEFLYER": pin.JointModelFreeFlyer,
    "PLANAR": pin.JointModelPlanar,
    "TRANSLATION": pin.JointModelTranslation,
}


def _replace_joints(model: pin.Model, replace: dict[str, str], source: str) -> pin.Model:
    """Rebuild the model with some joints replaced (``joint_name`` / ``joint_type``)."""
    for jn, jt in replace.items():
        if not model.existJointName(jn):
            raise ConfigError(f"{source}: joint_name {jn!r} is not a moving joint of the URDF "
                              f"{choices(jn, model.names[1:], 'moving joints')}")
        if jt not in _REPLACEMENTS:
            raise ConfigError(
                f"{source}: joint_type {jt!r} is unknown; valid: {', '.join(_REPLACEMENTS)}"
            )
    new = pin.Model()
    new.name = model.name
    for i in range(1, model.njoints):
        name = model.names[i]
        jm = _REPLACEMENTS[replace[name]]() if name in replace else model.joints[i]
        jid = new.addJoint(model.parents[i], jm, model.jointPlacements[i], name)
        new.appendBodyToJoint(jid, model.inertias[i], pin.SE3.Identity())
    for f in list(model.frames)[1:]:
        new.addFrame(pin.Frame(f.name, f.parentJoint, f.parentFrame, f.placement, f.type,
                               pin.Inertia.Zero()), False)
    return new
