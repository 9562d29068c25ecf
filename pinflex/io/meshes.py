"""Mesh files of a URDF: where they are (inside the package only) and reading them (trimesh).

A URDF names its meshes as ``package://NAME/rest``, relative paths, ``file://`` URLs or
absolute paths. pinflex resolves them with yourdfpy's filename handlers, but only inside
the *allowed roots*: the robot's package directory (the directory of ``robot.urdf``, or
the robot directory given) and the package directories the user names (``package_dir=``,
``--package-dir``, and the entries of ``ROS_PACKAGE_PATH``). A name that points anywhere
else (``package://NAME/../..``, ``../../x.stl`` leaving the package, a ``file://`` or an
absolute path outside) is skipped with a warning naming it: nothing outside the roots is
opened, so nothing outside is ever embedded into a ``pinflex view --html`` page.

Only files with a mesh suffix (:data:`MESH_SUFFIXES`) are handed to trimesh, and a file
trimesh cannot read as a triangle mesh is an error (or a warning for drawing) naming it.
"""

from __future__ import annotations

import logging
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.errors import InputFileError

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf", ".dae")
# what trimesh raises on a damaged or foreign file (no broad except: these are the ones
# its loaders are documented or seen to raise)
_READ_ERRORS = (ValueError, TypeError, KeyError, IndexError, OSError, EOFError,
                UnicodeDecodeError, struct.error, NotImplementedError, AttributeError)


@dataclass(frozen=True)
class Resolved:
    """Where a URDF mesh name leads.

    Attributes:
        path: the existing file inside an allowed root, or None.
        reason: why ``path`` is None ("" when found).
    """

    path: Path | None
    reason: str = ""


def package_roots(package_dir: Path | None,
                  extra: Sequence[str | Path] = ()) -> tuple[Path, ...]:
    """The directories meshes may be read from, resolved, without duplicates.

    Args:
        package_dir: the robot's own package directory (first root).
        extra: package directories the user names (each either a package or a directory
            of packages); ``ROS_PACKAGE_PATH`` entries are appended.
    """
    env = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    out: list[Path] = []
    for p in ([package_dir] if package_dir is not None else []) + [Path(e) for e in extra] + [
            Path(e) for e in env]:
        r = Path(p).expanduser().resolve()
        if r not in out:
            out.append(r)
    return tuple(out)


def _inside(path: Path, roots: Sequence[Path]) -> bool:
    r = path.resolve()
    return any(r == root or root in r.parents for root in roots)


def resolve_mesh(filename: str, urdf_path: Path, roots: Sequence[Path]) -> Resolved:
    """Resolve a URDF mesh name to a file inside ``roots`` (nothing outside is opened).

    ``package://NAME/rest`` is looked up as ``ROOT/rest`` for the robot's own package
    (the first root, whatever its directory is called), and as ``ROOT/rest`` when ROOT is
    named NAME (or NAME is empty: ``package:///rest``) or ``ROOT/NAME/rest`` for every
    root. A relative name is relative to the
    URDF's directory. A name with a ``..`` component after ``package://``, and any
    candidate whose real path (symbolic links followed) leaves the roots, is refused.

    Args:
        filename: the ``<mesh filename>`` as written.
        urdf_path: the URDF file.
        roots: allowed directories (:func:`package_roots`).

    Returns:
        The :class:`Resolved` file, or None with the reason.
    """
    from yourdfpy import filename_handler_relative

    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        parts = Path(rest).parts
        if ".." in parts or ".." in Path(pkg).parts or not rest:
            return Resolved(None, "'..' leads out of the package")
        handlers = []
        for k, root in enumerate(roots):
            if k == 0 or root.name == pkg or not pkg:
                handlers.append(partial(filename_handler_relative, dir=str(root)))
            if pkg:
                handlers.append(partial(filename_handler_relative, dir=str(root / pkg)))
        cands = [Path(h(fname=filename)) for h in handlers]
    elif filename.startswith("file://"):
        cands = [Path(filename[len("file://"):])]
    elif "://" in filename:
        return Resolved(None, f"the scheme {filename.split('://')[0]}:// is not supported")
    else:
        p = Path(filename)
        cands = [p if p.is_absolute() else urdf_path.parent / p]
    inside = [c for c in cands if _inside(c, roots)]
    if not inside:
        return Resolved(None, "it is outside the robot's package directory and the package "
                              "paths given (package_dir, ROS_PACKAGE_PATH)")
    found = next((c for c in inside if c.is_file()), None)
    if found is None:
        return Resolved(None, "not found")
    return Resolved(found.resolve())


def load_mesh(path: Path, where: str) -> Any:
    """Read a mesh file with trimesh as one triangle mesh.

    Args:
        path: the file (resolved by :func:`resolve_mesh`).
        where: prefix of error messages (file and link).

    Returns:
        The ``trimesh.Trimesh``.

    Raises:
        InputFileError: not a mesh suffix, or trimesh cannot read triangles from it.
    """
    import trimesh

    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputFileError(
            f"{where}: {path.name} is not a mesh file (suffix {path.suffix or 'none'}; "
            f"valid: {', '.join(MESH_SUFFIXES)})"
        )
    try:
        mesh = trimesh.load(str(path), force="mesh")
    except ImportError as exc:  # a format whose reader is an optional package (.dae: pycollada)
        raise InputFileError(
            f"{where}: {path.name}: trimesh needs a package to read {path.suffix} files ({exc})"
        ) from exc
    except _READ_ERRORS as exc:
        raise InputFileError(f"{where}: {path.name} cannot be read as a mesh ({exc})") from exc
    faces = getattr(mesh, "faces", None)
    verts = getattr(mesh, "vertices", None)
    if faces is None or verts is None or len(faces) == 0:
        raise InputFileError(f"{where}: {path.name} holds no triangles")
    if not np.all(np.isfinite(np.asarray(verts))):
        raise InputFileError(f"{where}: {path.name} has vertices that are NaN or infinite")
    return mesh


def mesh_bounds(path: Path) -> tuple[FloatArray, FloatArray] | None:
    """(min, max) corners of a mesh file's vertices [file units], or None if unreadable.

    An unreadable file is logged as a warning naming it (drawing goes on without it).
    """
    try:
        mesh = load_mesh(path, "mesh")
    except InputFileError as exc:
        log.warning("%s", exc)
        return None
    b = np.asarray(mesh.bounds, dtype=float)
    return b[0].copy(), b[1].copy()
