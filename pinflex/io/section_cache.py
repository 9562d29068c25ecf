"""Sections cut from meshes, kept on disk between runs (``section = "auto"`` on a mesh link).

Cutting a mesh link's sections (:func:`pinflex.io.mesh_sections.mesh_sections`) imports
trimesh and sectionproperties, about 1.4 s of a command on the Gepetto Delta before any
cut is solved, then solves each cut of a new shape (about a second each). A command run
again on the same package finds them here instead: :func:`sections_file` names a link's
file by a hash of everything its sections depend on (the mesh file's bytes and name, its
placement and scale, the beam's ends and reference axes, the stations, Poisson's ratio,
the link's message prefix, the sources of the cutting code and the installed trimesh,
shapely and sectionproperties); :func:`load_sections` and :func:`store_sections` read and
write it. The warnings the cuts gave are kept with them and said again, as when cut.

The directory and its files are :mod:`pinflex.io.disk_cache`'s (``PINFLEX_CACHE_DIR``;
``off`` turns it off). A file is JSON (floats written as ``repr``, read back bit for bit);
one that does not read is logged and the link cut again. A mesh that cannot be cut
cleanly is not kept: its error comes at every run.
"""

from __future__ import annotations

import hashlib
import json
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pinflex.core.sections import Section
from pinflex.io.disk_cache import cache_dir, installed, read, write

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

FORMAT = "pinflex-mesh-sections-1"
"""Changes when what a file holds changes."""

_HERE = Path(__file__).parent
_CODE = (_HERE / "mesh_sections.py", _HERE / "meshes.py", Path(__file__),
         _HERE.parent / "core" / "elements" / "beam.py", _HERE.parent / "core" / "sections.py")
"""The sources the sections depend on (the cutting, the mesh reader, this file's format,
the beam's local axes, the Section record)."""

_LIBRARIES = ("trimesh", "shapely", "sectionproperties")

Warnings = list[tuple[str, str]]
"""(kind, message) of each warning a link's cuts gave."""


def sections_file(mesh_file: Path, origin: FloatArray, scale: Sequence[float], a: FloatArray,
                  b: FloatArray, z_ref: FloatArray, x_ref: FloatArray,
                  element_mids: Sequence[float], nu: float, where: str) -> Path | None:
    """The cache file of a link's sections (the arguments of ``mesh_sections``), or None.

    None when there is no cache directory, or the mesh file cannot be read (the cutting
    says what is wrong with it).
    """
    where_dir = cache_dir()
    if where_dir is None:
        return None
    try:
        data = mesh_file.read_bytes()
    except OSError:
        return None
    h = hashlib.sha256(FORMAT.encode() + b"\0")
    h.update(f"{sys.version_info[:2]}\0{mesh_file.name}\0{where}\0{nu!r}\0".encode())
    h.update(hashlib.sha256(data).digest())
    for x in (origin, scale, a, b, z_ref, x_ref, element_mids):
        arr = np.ascontiguousarray(x, dtype=np.float64)
        h.update(f"{arr.shape}".encode() + arr.tobytes())
    for src in _CODE:
        h.update(src.read_bytes())
    for lib in _LIBRARIES:
        h.update(installed(lib))
    return where_dir / f"sections-{h.hexdigest()[:40]}.json"


def load_sections(file: Path) -> tuple[tuple[Section, ...], Warnings] | None:
    """The sections and warnings kept in ``file``, or None (not there, or damaged: logged)."""
    blob = read(file)
    if blob is None:
        return None
    try:
        doc = json.loads(blob)
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            raise ValueError("not a file of mesh sections")
        sections = tuple(_section(s) for s in doc["sections"])
        warnings = [(str(k), str(m)) for k, m in doc["warnings"]]
    except (ValueError, KeyError, TypeError, RecursionError) as exc:  # json's: ValueErrors
        log.warning("%s: damaged cache file of mesh sections (%s): the link's mesh is cut "
                    "again", file, exc)
        return None
    if not sections:
        log.warning("%s: a cache file of mesh sections without sections: the link's mesh is "
                    "cut again", file)
        return None
    return sections, warnings


def store_sections(file: Path, sections: tuple[Section, ...], warnings: Warnings) -> None:
    """Keep a link's sections and the warnings its cuts gave in ``file``."""
    doc = {"format": FORMAT,
           "sections": [[s.A, s.Iy, s.Iz, s.J, s.ky, s.kz, s.shape, list(s.dims), s.source]
                        for s in sections],
           "warnings": [list(w) for w in warnings]}
    write(file.parent, "sections", file, json.dumps(doc).encode(),
          "mesh sections are cut at every run")


def _section(row: Any) -> Section:
    """A :class:`Section` from its stored row, its types checked."""
    A, Iy, Iz, J, ky, kz, shape, dims, source = row
    if not (isinstance(shape, str) and isinstance(source, str) and isinstance(dims, list)):
        raise TypeError("a section's shape, dimensions or source has the wrong type")
    return Section(_float(A), _float(Iy), _float(Iz), _float(J),
                   ky=None if ky is None else _float(ky), kz=None if kz is None else _float(kz),
                   shape=shape, dims=tuple(_float(d) for d in dims), source=source)


def _float(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise TypeError(f"{v!r} is not a finite number")
    return float(v)
