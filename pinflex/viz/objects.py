"""meshcat objects: materials, URDF visuals, tubes, slices of bent links (meshcat only).

meshcat is the optional extra ``pinflex[viz]``: :func:`meshcat_module` raises
:class:`~pinflex.errors.MissingExtraError` with the install command when it is missing.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import MissingExtraError
from pinflex.io.meshes import load_mesh
from pinflex.viz.centreline import BeamDrawing
from pinflex.viz.visuals import Visual

if TYPE_CHECKING:
    from pinflex.viz.bending import Slice

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

INSTALL = 'pip install "pinflex[viz]"'


def meshcat_module() -> Any:
    """Import meshcat (and its geometry and animation modules)."""
    try:
        import meshcat
        import meshcat.animation  # noqa: F401
        import meshcat.geometry  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError(
            f"drawing needs meshcat, which is not installed: {INSTALL}") from exc
    return meshcat


def hex_colour(rgba: tuple[float, ...]) -> int:
    """0xRRGGBB of an (r, g, b, ...) colour in [0, 1]."""
    r, g, b = (int(round(255 * max(0.0, min(1.0, c)))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def material(rgba: tuple[float, ...], opacity: float | None = None) -> Any:
    """A Lambert material of that colour (opacity: the colour's alpha unless given)."""
    mg = meshcat_module().geometry
    a = float(rgba[3]) if opacity is None else opacity
    return mg.MeshLambertMaterial(color=hex_colour(rgba), opacity=a, transparent=a < 1.0,
                                  depthWrite=a >= 1.0)


def _rotated(base: type, R: FloatArray) -> type:
    """Make a meshcat geometry class with an intrinsic rotation (meshcat flattens row-major)."""
    T = np.eye(4)
    T[:3, :3] = R
    return type(f"Rotated{base.__name__}", (base,), {"intrinsic_transform": lambda self: T.T})


_Y_TO_Z = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # three.js cylinders lie along y
_Y_TO_X = np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]])


def _mesh_geometry(path: Path) -> Any:
    mg = meshcat_module().geometry
    ext = path.suffix.lower()
    if ext == ".stl":
        return mg.StlMeshGeometry.from_file(str(path))
    if ext == ".obj":
        return mg.ObjMeshGeometry.from_file(str(path))
    if ext == ".dae":
        return mg.DaeMeshGeometry.from_file(str(path))
    import trimesh  # a dependency of pinflex; imported here because it is slow to import

    mesh = load_mesh(path, str(path.parent))  # already checked by read_visuals
    return mg.ObjMeshGeometry(trimesh.exchange.obj.export_obj(mesh))


def visual_object(v: Visual, size: float) -> tuple[Any, FloatArray] | None:
    """(meshcat geometry, extra 4x4 in the visual frame) of a URDF visual."""
    mg = meshcat_module().geometry
    S = np.eye(4)
    if v.kind == "box":
        return mg.Box(list(v.size)), S
    if v.kind == "cylinder":
        return _rotated(mg.Cylinder, _Y_TO_Z)(v.size[1], v.size[0]), S
    if v.kind == "sphere":
        return mg.Sphere(v.size[0]), S
    if v.kind == "mesh" and v.mesh is not None:
        geo = _mesh_geometry(v.mesh)
        if geo is None:
            log.warning("link %r: mesh %s cannot be read without trimesh (%s); not drawn",
                        v.link, v.mesh.name, INSTALL)
            return None
        S[:3, :3] = np.diag(v.size)
        return geo, S
    return None


def line_object(points: FloatArray, rgba: tuple[float, ...], opacity: float = 1.0) -> Any:
    """A polyline through (k, 3) points."""
    mg = meshcat_module().geometry
    pts = np.asarray(points, dtype=np.float32)
    seg = np.repeat(pts, 2, axis=0)[1:-1] if len(pts) > 1 else np.vstack([pts, pts])
    return mg.LineSegments(mg.PointsGeometry(seg.T),
                           mg.LineBasicMaterial(color=hex_colour(rgba), linewidth=3,
                                                opacity=opacity, transparent=opacity < 1.0))


def _rot_between(a: FloatArray, b: FloatArray) -> FloatArray:
    """Return the smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    import pinocchio as pin

    c = np.cross(a, b)
    s, d = float(np.linalg.norm(c)), float(np.dot(a, b))
    if s < 1e-12:
        if d > 0:
            return np.eye(3)
        perp = np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])
        return np.asarray(pin.exp3(math.pi * perp / np.linalg.norm(perp)))
    return np.asarray(pin.exp3(c / s * math.atan2(s, d)))


def segment_transforms(
    c: FloatArray, c0: FloatArray, axes: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Placements and axial stretch of the tube segments along a centreline.

    Args:
        c: (k, 3) centreline [m].
        c0: (k, 3) the centreline at rest [m].
        axes: (3, 3) rows = the beam's local x, y, z at rest.

    Returns:
        ((k-1, 4, 4) placements whose x axis runs along each segment, (k-1,) length ratio).

    """
    n = c.shape[0] - 1
    T = np.tile(np.eye(4), (n, 1, 1))
    stretch = np.ones(n)
    R0 = axes.T  # columns = local axes
    for j in range(n):
        d, d0 = c[j + 1] - c[j], c0[j + 1] - c0[j]
        L, L0 = float(np.linalg.norm(d)), float(np.linalg.norm(d0))
        T[j, :3, :3] = _rot_between(d0 / L0, d / L) @ R0
        T[j, :3, 3] = 0.5 * (c[j] + c[j + 1])
        stretch[j] = L / L0
    return T, stretch


def beam_segment(b: BeamDrawing, length: float) -> Any:
    """One segment of the default tube of a flexible link without visuals (along x)."""
    mg = meshcat_module().geometry
    if b.shape == "box":
        return mg.Box([length, b.dims[0], b.dims[1]])
    cls = _rotated(mg.Cylinder, _Y_TO_X)

    def lower(self: Any, object_data: Any) -> dict[str, Any]:
        d: dict[str, Any] = mg.Cylinder.lower(self, object_data)
        d["openEnded"] = True  # no end caps: the chain of segments reads as one tube
        return d

    return type("TubeSegment", (cls,), {"lower": lower})(length, b.dims[0])




def slice_object(sl: Slice) -> Any:
    """A slice of a bent link as a binary-STL mesh geometry (world coordinates at rest)."""
    import trimesh

    mg = meshcat_module().geometry
    mesh = trimesh.Trimesh(sl.vertices, sl.faces, process=False)
    return mg.MeshGeometry(mesh.export(file_type="stl"), "stl")
