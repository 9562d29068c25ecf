"""The URDF visuals of a robot's links: primitives and meshes, read for drawing.

:func:`read_visuals` reads every link's ``<visual>`` elements through
:func:`pinflex.io.urdf.read_urdf`; a mesh that cannot be found or read is drawn as a line.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError
from pinflex.io.meshes import load_mesh, package_roots
from pinflex.io.meshes import mesh_bounds as _bounds
from pinflex.io.meshes import resolve_mesh as _resolve
from pinflex.io.urdf import read_urdf

__all__ = ["GREY", "Visual", "mesh_bounds", "read_visuals", "resolve_mesh"]

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

GREY = (0.62, 0.64, 0.68, 1.0)


@dataclass(frozen=True)
class Visual:
    """One URDF ``<visual>`` of a link.

    Attributes:
        name: unique name, ``"<link>_<k>"``.
        link: URDF link it belongs to.
        kind: "box", "cylinder", "sphere", "mesh" or "line" (a link whose mesh is missing).
        size: box (x, y, z); cylinder (radius, length); sphere (radius,); mesh scale
            (sx, sy, sz); line () [m].
        origin: (4, 4) placement in the link frame.
        rgba: colour, from the URDF material or grey.
        mesh: resolved mesh file (kind "mesh").
        points: (k, 3) polyline in the link frame [m] (kind "line").

    """

    name: str
    link: str
    kind: str
    size: tuple[float, ...]
    origin: FloatArray
    rgba: tuple[float, float, float, float] = GREY
    mesh: Path | None = None
    points: FloatArray | None = None

    def extent_points(self) -> FloatArray:
        """(k, 3) points of the geometry's bounding box in the link frame [m]."""
        if self.kind == "box":
            h = 0.5 * np.array(self.size)
        elif self.kind == "cylinder":
            h = np.array([self.size[0], self.size[0], 0.5 * self.size[1]])
        elif self.kind == "sphere":
            h = np.full(3, self.size[0])
        elif self.kind == "line" and self.points is not None:
            return np.asarray(self.points)
        elif self.kind == "mesh" and self.mesh is not None:
            b = mesh_bounds(self.mesh)
            if b is None:
                return np.asarray(self.origin[None, :3, 3])
            lo, hi = b[0] * np.array(self.size), b[1] * np.array(self.size)
            c = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
            pts = lo + c * (hi - lo)
            return np.asarray(pts @ self.origin[:3, :3].T + self.origin[:3, 3])
        else:
            h = np.zeros(3)
        c = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)]) * h
        return np.asarray(c @ self.origin[:3, :3].T + self.origin[:3, 3])


def mesh_bounds(path: Path) -> tuple[FloatArray, FloatArray] | None:
    """(min, max) corners of a mesh file's vertices [file units], or None if unreadable.

    Read by :func:`pinflex.io.meshes.mesh_bounds` (trimesh; an unreadable file is logged).
    """
    return _bounds(path)


def resolve_mesh(filename: str, urdf_path: Path, package_dir: Path | None) -> Path | None:
    """Find a URDF mesh file inside the robot's package (or ``ROS_PACKAGE_PATH``).

    See :func:`pinflex.io.meshes.resolve_mesh`: names leading outside the package are
    refused (None).

    Returns:
        The existing file, or None.

    """
    return _resolve(filename, urdf_path, package_roots(package_dir or urdf_path.parent)).path


def read_visuals(
    urdf_path: Path, package_dir: Path | None, package_path: tuple[Path, ...] = ()
) -> tuple[dict[str, list[Visual]], list[str]]:
    """Every link's ``<visual>`` elements (primitives and meshes), from the URDF reader.

    The URDF is read by :func:`pinflex.io.urdf.read_urdf` (yourdfpy). A mesh that cannot
    be found, that trimesh cannot read, or whose name leads outside the robot's package
    and the package paths given, is reported in the returned warnings and replaced by a
    "line" visual from the link's origin to its child joints; nothing outside is read.

    Args:
        urdf_path: the URDF file.
        package_dir: the robot's package directory (default: the URDF's).
        package_path: more package directories meshes may come from.

    Returns:
        ({link: visuals}, warnings).

    """
    info = read_urdf(urdf_path, package_dir, package_path)
    kids: dict[str, list[FloatArray]] = {}
    for j in info.joints.values():
        H = np.eye(4) if j.origin is None else j.origin
        kids.setdefault(j.parent, []).append(H[:3, 3])
    out: dict[str, list[Visual]] = {}
    warnings: list[str] = []
    for ln, li in info.links.items():
        vis: list[Visual] = []
        for k, g in enumerate(li.visuals):
            name = f"{ln}_{k}"
            rgba = g.rgba or GREY
            if g.kind != "mesh":
                vis.append(Visual(name, ln, g.kind, g.size, g.origin, rgba))
            else:
                missing = g.missing
                if g.mesh is not None:
                    try:
                        load_mesh(g.mesh, f"{urdf_path.name}: link {ln!r}")
                    except InputFileError as exc:
                        missing = str(exc)
                if not missing:
                    vis.append(Visual(name, ln, "mesh", g.size, g.origin, rgba, g.mesh))
                    continue
                msg = (f"{urdf_path.name}: link {ln!r}: mesh {g.filename!r} skipped "
                       f"({missing}); drawn as a line")
                warnings.append(msg)
                log.warning(msg)
                pts = np.array([np.zeros(3), g.origin[:3, 3], *kids.get(ln, [])])
                vis.append(Visual(name, ln, "line", (), np.eye(4), rgba, None, pts))
        if vis:
            out[ln] = vis
    return out, warnings
