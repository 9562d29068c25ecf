"""Beam sections cut from a link's own mesh (``section = "auto"`` on a mesh link).

The mesh (a closed, watertight triangle mesh: STL, OBJ, ... read by trimesh) is placed in
the link frame (its ``<origin>`` and ``scale``) and cut by planes perpendicular to the
beam axis (end 1 -> end 2) at stations along the span. Each cut is a set of polygons in
the beam's local (y, z) axes (spec: x from end 1 to end 2; z = the link frame's z made
perpendicular to x, or the link's x when the beam runs along z; y = z cross x), whose
area A, second moments Iy, Iz about the cut's centroid, St-Venant torsion constant J and
shear areas come from sectionproperties (a finite-element solution of the warping
function: a polygon's J is not its polar moment).

Stations: one cut per beam element, at the element's mid-point, but never closer to an
end than :data:`MARGIN` of the span (bosses, clevises and bearing seats at the joints are
not the beam). When every cut agrees within :data:`UNIFORM` the link is prismatic and gets
one section; otherwise each element gets its own.

sectionproperties is the optional extra ``mesh`` (``pip install "pinflex[mesh]"``). A
link's sections are kept on disk between runs (:mod:`pinflex.io.section_cache`): a run
that finds them imports neither trimesh nor sectionproperties.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from pinflex.core.elements.beam import local_axes
from pinflex.core.sections import Section
from pinflex.errors import MissingExtraError, ModelError
from pinflex.io.meshes import load_mesh
from pinflex.io.section_cache import Warnings, load_sections, sections_file, store_sections

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

MARGIN = 0.15  # stations stay this fraction of the span away from each end
UNIFORM = 0.005  # cuts within this relative spread of A, Iy, Iz, J: one (prismatic) section
MESH_DIVISIONS = 400  # finite elements per cut: element area = A / MESH_DIVISIONS
SAME_SHAPE = 1e-6  # cuts scaled to unit area whose exact moments agree so: one solve
INSTALL = 'pip install "pinflex[mesh]"'


def _sectionproperties() -> tuple[Any, Any, Any]:
    try:
        from sectionproperties.analysis.section import Section as SpSection
        from sectionproperties.pre.geometry import Geometry
        from sectionproperties.pre.pre import Material as SpMaterial
    except ImportError as exc:
        raise MissingExtraError(
            f'section = "auto" on a mesh needs sectionproperties: {INSTALL}'
        ) from exc
    return SpSection, Geometry, SpMaterial


def stations_for(element_mids: Sequence[float], length: float) -> list[float]:
    """Where the cuts are: each element's mid-point, kept inside the span's inner part.

    Args:
        element_mids: arc length of each element's mid-point from end 1 [m].
        length: span L [m].

    Returns:
        One station [m] per element, clamped to [MARGIN L, (1 - MARGIN) L].
    """
    lo, hi = MARGIN * length, (1.0 - MARGIN) * length
    return [min(max(float(s), lo), hi) for s in element_mids]


def placed_mesh(mesh_file: Path, origin: FloatArray, scale: Sequence[float], where: str) -> Any:
    """The mesh in the link frame (vertices scaled, then placed by ``origin``), checked closed.

    Raises:
        InputFileError: not a readable mesh.
        ModelError: the mesh is not watertight (naming ``where`` and the file).
    """
    mesh = load_mesh(mesh_file, where).copy()
    mesh.apply_scale(np.asarray(scale, dtype=float))
    mesh.apply_transform(np.asarray(origin, dtype=float))
    if not mesh.is_watertight:
        raise ModelError(
            f"{where}: mesh {mesh_file.name} is not closed (watertight): its cuts are not "
            f"areas; repair it (e.g. trimesh.repair.fill_holes) or give the section explicitly"
        )
    return mesh


def cut_polygons(mesh: Any, origin: FloatArray, axes: FloatArray, where: str,
                 station: float) -> list[Any]:
    """Shapely polygons of the cut at ``origin`` perpendicular to ``axes[0]``, in (y, z) [m].

    Raises:
        ModelError: the plane misses the mesh, or the cut is not closed polygons.
    """
    path = mesh.section(plane_origin=origin, plane_normal=axes[0])
    msg = (f"{where}: the mesh cannot be cut cleanly at s = {station:.6g} m along the beam "
           f"axis")
    if path is None:
        raise ModelError(f"{msg} (the plane misses the mesh: is the beam axis inside it?)")
    T = np.eye(4)
    T[:3, :3] = np.stack([axes[1], axes[2], axes[0]])
    T[:3, 3] = -T[:3, :3] @ origin
    to_2d = getattr(path, "to_2D", None) or path.to_planar  # to_planar: trimesh < 4.5
    planar, _ = to_2d(to_2D=T, check=False)
    polys = list(planar.polygons_full)
    if not polys or any(not p.is_valid or p.area <= 0.0 for p in polys):
        raise ModelError(f"{msg} (the cut is not a set of closed polygons)")
    return polys


def _solve(scaled: list[Any], nu: float) -> dict[str, float]:
    """A cut scaled to unit area, solved by sectionproperties: its properties, scaled."""
    SpSection, Geometry, SpMaterial = _sectionproperties()
    mat = SpMaterial("m", elastic_modulus=1.0, poissons_ratio=nu, yield_strength=1.0,
                     density=1.0, color="w")
    geom = Geometry(scaled[0], material=mat)  # cut_polygons gives at least one
    for p in scaled[1:]:
        geom = geom + Geometry(p, material=mat)
    geom = geom.create_mesh(mesh_sizes=1.0 / MESH_DIVISIONS)
    sec = SpSection(geom)
    sec.calculate_geometric_properties()
    sec.calculate_warping_properties()
    a = float(sec.get_ea())
    ixx, iyy, ixy = (float(v) for v in sec.get_eic())
    asy, asz = (float(v) for v in sec.get_eas())
    cy, cz = (float(v) for v in sec.get_c())
    return {"A": a, "Iy": ixx, "Iz": iyy, "Iyz": ixy, "J": float(sec.get_ej()),
            "ky": asy / a, "kz": asz / a, "cy": cy, "cz": cz}


def _properties(polys: list[Any], nu: float, cache: dict[object, object]) -> dict[str, float]:
    """A, Iy, Iz, Iyz, J, ky, kz and the centroid (cy, cz) of a cut [SI].

    Solved once per shape (:func:`_shape`): cuts of one shape share the section.
    """
    import shapely

    area = float(sum(p.area for p in polys))
    c = math.sqrt(area)  # work in units of sqrt(A): well-scaled numbers for the solver
    # collinear points (where the plane crosses a face's triangles) removed: identical cuts
    # of a prismatic link are one key
    scaled = [shapely.affinity.scale(p.simplify(1e-6 * c), 1.0 / c, 1.0 / c, origin=(0, 0))
              for p in polys]
    key = ("cut", round(nu, 6), tuple(sorted(
        shapely.set_precision(p, 1e-6).normalize().wkt for p in scaled)))
    hit = cache.get(key)
    if isinstance(hit, dict):
        out = dict(hit)
    else:
        shape, (cy, cz) = _shape(scaled)
        similar = cast("list[tuple[FloatArray, dict[str, float]]]",
                       cache.setdefault(("cut shapes", round(nu, 6)), []))
        same = next((found for other, found in similar
                     if np.all(np.abs(other - shape) <= SAME_SHAPE)), None)
        if same is None:
            out = {**_solve(_centred(scaled, cy, cz), nu), "cy": cy, "cz": cz}
            similar.append((shape, {k: v for k, v in out.items() if k not in ("cy", "cz")}))
        else:  # another cut's shape, at this cut's place
            out = {**same, "cy": cy, "cz": cz}
        cache[key] = dict(out)
    for k, p in (("A", 2), ("Iy", 4), ("Iz", 4), ("Iyz", 4), ("J", 4), ("cy", 1), ("cz", 1)):
        out[k] *= c**p
    return out


CENTRED_GRID = 1e-9
"""Grid a cut scaled to unit area is snapped to once centred, before it is solved."""


def _centred(scaled: list[Any], cy: float, cz: float) -> list[Any]:
    """A cut (scaled to unit area) moved to its centroid, snapped and normalised.

    What sectionproperties is given: a section's properties do not depend on where the
    cut lies, but its mesh of the cut does, at the solve's own accuracy (one bar's cut at
    four places: J spread by 4.7e-6, tests/test_mesh_sections.py; a Gepetto Delta bar's J
    differed by 1.7e-5 between two runs, one of them with sections kept on disk by an
    earlier run). Moved to its centroid, snapped to
    :data:`CENTRED_GRID` and in shapely's normal form, the cuts of one shape are one
    input, whichever is solved first and whatever was kept from earlier runs.
    """
    import shapely

    return [shapely.set_precision(shapely.affinity.translate(p, -cy, -cz),
                                  CENTRED_GRID).normalize() for p in scaled]


def _shape(scaled: list[Any]) -> tuple[FloatArray, tuple[float, float]]:
    """What two cuts (scaled to unit area) must share to be one section, and the centroid.

    The polygons' count and holes, their area, second moments about their centroid
    (trimesh's exact polygon formulas) and perimeter: a section's stiffness does not
    depend on where the cut lies in the plane. Cuts of a prismatic mesh at other stations
    cross other triangles, and a link's axis need not be the mesh's: the same shape,
    shifted, up to rounding of its vertices, which the exact key of :func:`_properties`
    tells apart. Without this, the Gepetto 5-bar with 20 elements per link took 33
    sectionproperties solves (25 s).
    """
    from trimesh.path.polygons import second_moments

    area = sum(p.area for p in scaled)
    cy = sum(p.area * p.centroid.x for p in scaled) / area
    cz = sum(p.area * p.centroid.y for p in scaled) / area
    iyy, izz, iyz = np.sum([second_moments(p) for p in scaled], axis=0)  # about the origin
    shape = np.array([len(scaled), sum(len(p.interiors) for p in scaled), area,
                      iyy - area * cz * cz, izz - area * cy * cy, iyz - area * cy * cz,
                      sum(p.length for p in scaled)])
    return shape, (float(cy), float(cz))


def mesh_sections(mesh_file: Path, origin: FloatArray, scale: Sequence[float],
                  ends: Sequence[FloatArray], z_ref: FloatArray, x_ref: FloatArray,
                  element_mids: Sequence[float], nu: float, where: str,
                  cache: dict[object, object] | None = None) -> tuple[Section, ...]:
    """Sections of a mesh link, one per element or one for a prismatic link.

    Args:
        mesh_file: the resolved mesh file.
        origin: (4, 4) placement of the mesh in the link frame.
        scale: (3,) mesh scale factors [-].
        ends: the beam's two end points in the link frame [m].
        z_ref: (3,) the link frame's z axis in that frame.
        x_ref: (3,) the link frame's x axis (local z when the beam runs along z_ref).
        element_mids: arc length of each element's mid-point from end 1 [m].
        nu: Poisson's ratio of the material [-] (shear areas).
        where: prefix of messages (flex.toml key of the link).
        cache: the sections of each link geometry and stations (another beam theory or
            reduction of the same mesh cuts nothing again), results by cut geometry
            (identical cuts are solved once), and the warnings already said (each is
            said once per link).

    Returns:
        A 1-tuple (prismatic) or one section per element, each with a ``source`` naming
        the file and its station.

    Raises:
        MissingExtraError: sectionproperties is not installed (and the sections are not
            kept on disk from an earlier run).
        ModelError: a mesh that is not closed or cannot be cut cleanly, naming the link.
    """
    cache = {} if cache is None else cache
    a, b = (np.asarray(e, dtype=float) for e in ends)
    # per link (``where``): each link says its own warnings
    key = ("sections", where, str(mesh_file), np.asarray(origin, dtype=float).tobytes(),
           tuple(float(v) for v in scale), a.tobytes(), b.tobytes(),
           np.asarray(z_ref, dtype=float).tobytes(), np.asarray(x_ref, dtype=float).tobytes(),
           tuple(float(s) for s in element_mids), round(nu, 6))
    hit = cache.get(key)
    if isinstance(hit, tuple):
        return cast("tuple[Section, ...]", hit)
    # kept on disk by a previous run (pinflex.io.section_cache): nothing imported, nothing cut
    file = sections_file(mesh_file, origin, scale, a, b, z_ref, x_ref, element_mids, nu,
                         where)
    kept = None if file is None else load_sections(file)
    if kept is None:
        _sectionproperties()
        out, warnings = _cut_sections(mesh_file, origin, scale, a, b, z_ref, x_ref,
                                      element_mids, nu, where, cache)
        if file is not None:
            store_sections(file, out, warnings)
    else:
        out, warnings = kept
        log.debug("%s: sections of %s from the cache (%s)", where, mesh_file.name, file)
    _say(warnings, where, mesh_file, cache)
    cache[key] = out
    return out


def _cut_sections(mesh_file: Path, origin: FloatArray, scale: Sequence[float], a: FloatArray,
                  b: FloatArray, z_ref: FloatArray, x_ref: FloatArray,
                  element_mids: Sequence[float], nu: float, where: str,
                  cache: dict[object, object]) -> tuple[tuple[Section, ...], Warnings]:
    """:func:`mesh_sections` of a link not cut before (``a``, ``b``: its ends).

    Returns its sections and the warnings its cuts give (said by the caller).
    """
    L = float(np.linalg.norm(b - a))
    axes = local_axes(a[None], b[None], np.stack([z_ref, x_ref])[None])[0]
    mesh = placed_mesh(mesh_file, origin, scale, where)
    st = stations_for(element_mids, L)
    props = []
    for s in st:
        polys = cut_polygons(mesh, a + s * axes[0], axes, where, s)
        props.append(_properties(polys, nu, cache))
    keys = ("A", "Iy", "Iz", "J")
    vals = np.array([[p[k] for k in keys] for p in props])
    spread = (vals.max(0) - vals.min(0)) / vals.max(0)
    warnings = _warnings(props, where, mesh_file)
    name = mesh_file.name
    if np.all(spread <= UNIFORM):
        mid = int(np.argmin([abs(s - 0.5 * L) for s in st]))
        p = props[mid]
        where_cut = ", ".join(f"{s / L:.3g}" for s in sorted(set(st)))
        src = (f"mesh {name}: prismatic, cut at s/L = {where_cut} (spread "
               f"{100 * float(spread.max()):.2g} %), sectionproperties")
        return (_section(p, src),), warnings
    return tuple(_section(p, f"mesh {name}: element {k + 1}, cut at s/L = {s / L:.3g}, "
                             f"sectionproperties")
                 for k, (p, s) in enumerate(zip(props, st, strict=True))), warnings


def _section(p: dict[str, float], source: str) -> Section:
    return Section(p["A"], p["Iy"], p["Iz"], p["J"], ky=p["ky"], kz=p["kz"], shape="mesh",
                   source=source)


def _warnings(props: list[dict[str, float]], where: str, mesh_file: Path) -> Warnings:
    """The link's warnings, (kind, message).

    Cuts off the beam axis, or principal axes off local y, z.
    """
    out = []
    off = max(math.hypot(p["cy"], p["cz"]) / math.sqrt(p["A"]) for p in props)
    if off > 0.1:
        d = max(math.hypot(p["cy"], p["cz"]) for p in props)
        out.append(("off axis", f"{where}: the cuts of {mesh_file.name} have their centroid "
                                f"up to {d:.3g} m off the beam axis ({100 * off:.0f} % of the "
                                f"section's size); the beam runs through the joints"))
    ang = max(abs(0.5 * math.degrees(math.atan2(-2.0 * p["Iyz"], p["Iy"] - p["Iz"])))
              for p in props)
    prod = max(abs(p["Iyz"]) / math.sqrt(p["Iy"] * p["Iz"]) for p in props)
    if prod > 0.01:
        out.append(("principal axes", f"{where}: the cuts of {mesh_file.name} have principal "
                                      f"axes up to {ang:.2g} deg from the beam's local y, z; "
                                      f"their product of inertia Iyz is ignored"))
    return out


def _say(warnings: Warnings, where: str, mesh_file: Path, cache: dict[object, object]) -> None:
    """Log a link's warnings, each once per link and ``cache`` (a robot's).

    Its sections are cut again (or read from the disk cache) for other options (another
    mesh, beam theory or reduction), and the same warning each time was noise.
    """
    said = cast("set[tuple[str, str, str]]", cache.setdefault(("warned",), set()))
    for kind, message in warnings:
        if (where, mesh_file.name, kind) not in said:
            said.add((where, mesh_file.name, kind))
            log.warning("%s", message)
