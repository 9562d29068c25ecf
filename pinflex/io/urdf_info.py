"""The URDF facts pinflex keeps: per-link inertials and geometry, and the joint list.

Frozen dataclasses, filled by the reader (:func:`pinflex.io.urdf.read_urdf`, which checks
every value first) or from a Pinocchio model (:mod:`pinflex.robot.from_pinocchio`):
:class:`UrdfInfo` holds a file's :class:`LinkInfo` (mass, centre of mass, inertia, visuals
and collisions as :class:`GeometryInfo`) and :class:`JointInfo` (type, parent, child,
placement, axis, limits) by name. Also the URDF conventions they follow: the joint types
(:data:`JOINT_TYPES`) and roll-pitch-yaw angles (:func:`rpy_matrix`). numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")


@dataclass(frozen=True)
class GeometryInfo:
    """One ``<visual>`` or ``<collision>`` of a link.

    Attributes:
        kind: "box", "cylinder", "sphere" or "mesh".
        size: box (x, y, z); cylinder (radius, length); sphere (radius,); mesh scale
            (sx, sy, sz) [m or -].
        origin: (4, 4) placement in the link frame.
        filename: the mesh name as written in the URDF ("" for primitives).
        mesh: the resolved mesh file (inside the allowed roots), or None.
        missing: why ``mesh`` is None for a mesh ("" otherwise).
        rgba: colour of a visual (its material, or the named material), or None.
    """

    kind: str
    size: tuple[float, ...]
    origin: FloatArray
    filename: str = ""
    mesh: Path | None = None
    missing: str = ""
    rgba: tuple[float, float, float, float] | None = None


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
        visuals: every ``<visual>``.
        collisions: every ``<collision>``.
    """

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray
    collision: tuple[str, tuple[float, ...], FloatArray] | None
    visuals: tuple[GeometryInfo, ...] = ()
    collisions: tuple[GeometryInfo, ...] = ()


@dataclass(frozen=True)
class JointInfo:
    """One URDF joint: name, type, parent link, child link (and its placement, axis, limits).

    Attributes:
        origin: (4, 4) placement of the joint frame in the parent link frame (None: unknown).
        axis: (3,) unit axis in the joint frame (None: unknown or fixed).
        lower: lower limit [m or rad], or None.
        upper: upper limit [m or rad], or None.
    """

    name: str
    type: str
    parent: str
    child: str
    origin: FloatArray | None = None
    axis: FloatArray | None = None
    lower: float | None = None
    upper: float | None = None


@dataclass(frozen=True)
class UrdfInfo:
    """Per-link data and the joint list of a URDF file.

    Attributes:
        path: the URDF file.
        name: ``<robot name>``.
        links, joints: by name, in file order.
        root: the root link.
        package_path: directories meshes may be read from (the robot's package first).
    """

    path: Path
    name: str
    links: dict[str, LinkInfo]
    joints: dict[str, JointInfo]
    root: str
    package_path: tuple[Path, ...] = field(default=())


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
