"""A flexible link's beam, built once in the link's own frame and cached on the Robot.

A flexible link becomes a beam between its two attachment points (parent joint origin
and the one other joint or closure frame on it), or the ``ends`` of flex.toml; other
attachments hang on the beam through nodes placed at their projections. The link's
attachments are fixed in its frame, so its stations, section, local matrices and any
reduction do not depend on the pose: :func:`local_beam` builds them once (keyed by the
link and the options that matter), :func:`placed` moves them to a pose.
"""

from __future__ import annotations

import logging
from collections.abc import MutableMapping
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.assembly.links import (
    beam_axes,
    element_lengths,
    link_matrices_key,
    local_link_matrices,
)
from pinflex.core.elements.beam import local_axes
from pinflex.core.families import craig_bampton_family, reduction_of
from pinflex.core.reduction import craig_bampton
from pinflex.core.sections import Material, Section, circle, describe, rectangle
from pinflex.core.structure import Beam, evolve
from pinflex.errors import ConfigError, ModelError
from pinflex.options import AUTO, Options
from pinflex.robot.robot import Robot
from pinflex.robot.sizes import check_link_memory

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]


def beam_key(ln: str, opts: Options) -> tuple[object, ...]:
    """The cache key of link ``ln``'s local beam: the options a beam depends on."""
    return ("beam", ln, opts.beam, opts.elements, opts.lumped, opts.reduce_key)


def local_beam(robot: Robot, ln: str, fid: int, atts: list[tuple[str, FloatArray]],
               data: pin.Data, opts: Options, scale: float) -> Beam:
    """The beam of link ``ln`` in its own frame (built, then kept in ``robot.cache``).

    Args:
        robot: the robot.
        ln: the flexible link.
        fid: its frame's index.
        atts: (label, (3,) world point [m]) of every attachment on the link at that pose.
        data: Pinocchio data at a configuration (frame placements updated).
        opts: the options.
        scale: the robot's size at that configuration [m].

    Raises:
        ConfigError: ``ends`` frames that do not move with the link (:func:`check_ends`).
    """
    key = beam_key(ln, opts)
    local = cast("Beam | None", robot.cache.get(key))
    if local is None:
        ident = pin.SE3.Identity()
        M = pin.updateFramePlacement(robot.model, data, fid)
        R, t = M.rotation, M.translation
        atts_local = [(n, R.T @ (p - t)) for n, p in atts]
        ends_local = None
        spec = robot.flex.links[ln]
        if spec.ends is not None:
            ends_local = check_ends(robot, ln, fid, data, scale)
        local = _beam(robot, ln, ident, atts_local, opts, scale, ends_local)
        if local.kind == "elements":  # its matrices in its own axes, built once
            Kl, Ml = local_link_matrices(local, robot.cache)
            local = replace(local, local_K=Kl, local_M=Ml)
        robot.cache[key] = local
    return local


ENDS_TEST_MOTION = 0.1
"""What every joint moves [rad or m] for :func:`check_ends`'s second configuration."""


def check_ends(robot: Robot, ln: str, fid: int, data: pin.Data, scale: float
               ) -> list[FloatArray]:
    """The ``ends`` frames of link ``ln`` in its frame [m]; refused if they do not move with it.

    A link's beam is built once in its frame and moved with the frame. An end frame whose
    origin moves in that frame (on another body away from the joint between them, or past
    a sliding joint) has no fixed place in it: the beam would run to where that frame was
    at one configuration only, a wrong model at every other. A frame on another body at
    the centre of a revolute or spherical joint of the link is fixed in it (the Gepetto
    Delta's ``closedloop2_A``, on ``sphere_4``). So each end's place in the link's frame at
    ``data``'s configuration is compared with its place at another one, every joint moved
    by :data:`ENDS_TEST_MOTION`.

    Args:
        robot: the robot.
        ln: the flexible link (flex.toml gives it ``ends``).
        fid: the link's frame index.
        data: Pinocchio data at a configuration (frames placed).
        scale: the robot's size [m]: places closer than 1e-9 of it are one.

    Raises:
        ConfigError: an end frame unknown, or moving in the link's frame, naming it.
    """
    model = robot.model
    where = f"{robot.flex.source}: links.{ln}.ends"
    ends = cast("tuple[str, str]", robot.flex.links[ln].ends)
    moved = model.createData()
    pin.framesForwardKinematics(model, moved, pin.integrate(
        model, pin.neutral(model), np.full(model.nv, ENDS_TEST_MOTION)))
    out = []
    for e in ends:
        f = robot.frame_id(e, where)
        here, there = (d.oMf[fid].actInv(d.oMf[f]).translation for d in (data, moved))
        if float(np.linalg.norm(here - there)) > 1e-9 * scale:
            raise ConfigError(
                f"{where}: frame {e!r} does not move with link {ln!r} (it is on link "
                f"{robot.frame_link.get(e, '?')!r}, past a joint of {ln!r}): give two "
                f"frames fixed on the link")
        out.append(np.array(here))
    return out


@dataclass(frozen=True)
class LocalBeams:
    """The flexible links' local beams for one option set, stacked to be placed at once.

    Attributes:
        beams: the local beams, in the structure's order.
        vectors: (k, 3) per beam its nodes, its matrix axes (if any), z_ref and x_ref,
            in its link's frame.
        owner: (k,) the beam of each row.
        points: rows that are points (nodes: moved by the frame's origin too).
        rows: per beam (first node row, end, first axes row or -1, z_ref row, x_ref row).
    """

    beams: tuple[Beam, ...]
    vectors: FloatArray
    owner: NDArray[np.intp]
    points: NDArray[np.intp]
    rows: tuple[tuple[int, int, int, int, int], ...]


def stacked(beams: list[Beam]) -> LocalBeams:
    """The :class:`LocalBeams` of beams built in their links' frames."""
    vectors: list[FloatArray] = []
    owner: list[int] = []
    points: list[int] = []
    rows = []
    n = 0
    for i, b in enumerate(beams):
        parts = [b.nodes] + ([] if b.axes is None else [b.axes]) + [b.z_ref[None], b.x_ref[None]]
        m = b.nodes.shape[0]
        a = -1 if b.axes is None else n + m
        rows.append((n, n + m, a, n + m + (0 if b.axes is None else 3),
                     n + m + (0 if b.axes is None else 3) + 1))
        points += range(n, n + m)
        k = sum(x.shape[0] for x in parts)
        owner += [i] * k
        vectors += parts
        n += k
    return LocalBeams(tuple(beams), np.concatenate(vectors) if vectors else np.zeros((0, 3)),
                      np.array(owner, dtype=np.intp), np.array(points, dtype=np.intp),
                      tuple(rows))


def placed(local: LocalBeams, R: FloatArray, t: FloatArray) -> list[Beam]:
    """The beams built in their links' frames, placed where the frames are.

    Args:
        local: the beams.
        R: (n, 3, 3) rotation of each beam's link frame.
        t: (n, 3) origin of each [m].

    Returns:
        The beams with nodes, reference axes and matrix axes in world coordinates.
    """
    W = np.einsum("kij,kj->ki", R[local.owner], local.vectors)
    W[local.points] += t[local.owner[local.points]]
    return [evolve(b, nodes=W[n0:n1], axes=None if a < 0 else W[a : a + 3], z_ref=W[z],
                   x_ref=W[x])
            for b, (n0, n1, a, z, x) in zip(local.beams, local.rows, strict=True)]


def _beam(robot: Robot, ln: str, M: pin.SE3, atts: list[tuple[str, FloatArray]],
          opts: Options, scale: float, ends_given: list[FloatArray] | None = None) -> Beam:
    """The beam of link ``ln`` (``ends_given``: its flex.toml ``ends``, :func:`check_ends`)."""
    fx = robot.flex
    spec = fx.links[ln]
    where = f"{fx.source}: links.{ln}"
    tol = 1e-9 * scale
    if ends_given is not None:
        ends = [np.asarray(e, dtype=float) for e in ends_given]
    else:
        distinct: list[tuple[str, FloatArray]] = []
        for name, p in atts:
            if all(np.linalg.norm(p - q) > tol for _, q in distinct):
                distinct.append((name, p))
        if len(distinct) != 2:
            names = ", ".join(n for n, _ in distinct)
            raise ModelError(
                f"{where}: the flexible link has {len(distinct)} attachment point(s) ({names}); "
                f"a beam runs between two: give ends = [\"frameA\", \"frameB\"]"
            )
        ends = [distinct[0][1], distinct[1][1]]
    L = float(np.linalg.norm(ends[1] - ends[0]))
    if L <= tol:
        raise ModelError(
            f"{where}: zero-length beam (its ends coincide at {np.round(ends[0], 6).tolist()} m)"
        )
    axis = (ends[1] - ends[0]) / L
    s_break = {0.0, L}
    for _, p in atts:
        s = float(np.dot(p - ends[0], axis))
        if tol < s < L - tol:
            s_break.add(s)
    brk = sorted(s_break)
    theory = opts.beam or spec.beam or fx.beam
    # A continuous link is exact with one member per segment between attachments.
    n_el = 1 if theory == "continuous" else (opts.elements or spec.elements or fx.elements)
    counts = [max(1, int(round(n_el * (b - a) / L))) for a, b in zip(brk[:-1], brk[1:],
                                                                       strict=True)]
    check_link_memory(6 * (1 + sum(counts)), where)  # before the link's nodes are made
    stations = np.concatenate([[0.0], *(np.linspace(a, b, k + 1)[1:]
                                        for a, b, k in zip(brk[:-1], brk[1:], counts,
                                                           strict=True))])
    nodes = ends[0][None, :] + stations[:, None] * axis[None, :]
    z_ref, x_ref = M.rotation[:, 2].copy(), M.rotation[:, 0].copy()
    if theory == "superelement":
        return _superelement(robot, ln, M, ends, brk, where)
    kind = "elements"
    if theory == "continuous":
        kind = "continuous"
        # the element theory of a continuous link: the link's, else [defaults]', else Euler
        theory = next((t for t in (spec.beam, fx.beam) if t in ("euler", "timoshenko")), "euler")
    if theory not in ("euler", "timoshenko"):
        raise ConfigError(
            f"{where}: beam = {theory!r} is unknown; valid: euler, timoshenko, continuous, "
            f"superelement"
        )
    if spec.material is None:
        raise ConfigError(f"{where}: no material")
    mat = fx.materials[spec.material]
    section = spec.section
    sections: tuple[Section, ...] | None = None
    if section == "auto":
        mids = [0.5 * (a + b) for a, b in zip(stations[:-1], stations[1:], strict=True)]
        auto = _auto_section(robot, ln, M, ends, z_ref, x_ref, where, mids, mat.nu)
        section, sections = auto[0], (auto if len(auto) > 1 else None)
        if sections is not None and kind == "continuous":
            raise ConfigError(
                f'{where}: beam = "continuous" needs a prismatic link, but the cuts of its '
                f'mesh vary along it: use beam = "euler" or "timoshenko"'
            )
    if not isinstance(section, Section):
        raise ConfigError(f"{where}: no section")
    if spec.mass == "urdf":
        m = robot.urdf.links[ln].mass
        if m <= 0.0:
            raise ConfigError(f'{where}: mass = "urdf" but the URDF gives the link no mass')
        volume = section.A * L if sections is None else float(
            sum(sc.A * (b - a) for sc, a, b in zip(sections, stations[:-1], stations[1:],
                                                   strict=True)))
        mat = Material(mat.E, mat.G, m / volume, mat.name)
    beam = Beam(ln, nodes, section, mat, theory, z_ref, x_ref,
                "lumped" if opts.lumped else "consistent", kind=kind, sections=sections)
    reduction = opts.reduction
    if reduction is not False and kind == "elements":
        bn = [int(np.argmin(np.abs(stations - b))) for b in brk]
        if reduction == AUTO:
            beam = reduce_beam_auto(beam, bn, robot.cache)
        else:
            beam = reduce_beam(beam, bn, int(reduction), robot.cache)
    return beam


def reduce_beam(beam: Beam, boundary_nodes: list[int], n_modes: int,
                cache: MutableMapping[Any, Any] | None = None) -> Beam:
    """Craig-Bampton reduction of a meshed beam onto some of its nodes.

    The reduction is done in the beam's local axes, where the matrices do not depend on
    the pose, and cached; the reduced link keeps ``n_modes`` fixed-interface modes as
    internal coordinates and a recovery matrix for the full mesh.

    Args:
        beam: a beam of kind "elements".
        boundary_nodes: indices of the nodes kept (ends and attachment nodes).
        n_modes: number of fixed-interface modes kept (capped by the interior size).
        cache: the caller's cache (a Robot's): equal links share their element mesh
            (:func:`~pinflex.core.assembly.links.local_link_matrices`).
    """
    bn = sorted(set(boundary_nodes))
    m = beam.nodes.shape[0]
    interior = 6 * (m - len(bn))
    if interior == 0:
        return beam
    k = max(0, min(int(n_modes), interior - 1))
    Kl, Ml = local_link_matrices(beam, cache)
    stations = np.linalg.norm(beam.nodes - beam.nodes[0], axis=1)
    dofs = [6 * i + d for i in bn for d in range(6)]
    Kr, Mr, T = craig_bampton(Kl, Ml, dofs, k, element_lengths(beam))
    return replace(beam, nodes=beam.nodes[bn].copy(), local_K=Kr, local_M=Mr,
                   axes=beam_axes(beam), n_internal=k, recovery=(stations, T), kind="reduced",
                   reduction=reduction_of(Kl, Ml, dofs, T))


def reduce_beam_auto(beam: Beam, boundary_nodes: list[int],
                     cache: MutableMapping[Any, Any] | None = None) -> Beam:
    """A meshed beam reduced onto some of its nodes with every fixed-interface mode.

    :func:`pinflex.core.autoreduce.solve_auto` keeps, per pose, the leading modes the
    requested band needs (a slice of these matrices). With ``cache`` (the Robot's), links
    whose local matrices and boundary are equal share one reduction (keyed by value).
    """
    bn = sorted(set(boundary_nodes))
    m = beam.nodes.shape[0]
    if m == len(bn):
        return beam
    lengths = element_lengths(beam)
    made_of = link_matrices_key(beam, lengths) if beam.local_K is None else None
    Kl, Ml = local_link_matrices(beam, cache, made_of)
    stations = np.linalg.norm(beam.nodes - beam.nodes[0], axis=1)
    dofs = [6 * i + d for i in bn for d in range(6)]
    Kr, Mr, T, red = craig_bampton_family(Kl, Ml, dofs, cache, lengths, inputs=made_of)
    return evolve(beam, nodes=beam.nodes[bn].copy(), local_K=Kr, local_M=Mr,
                  axes=beam_axes(beam), n_internal=Kr.shape[0] - len(dofs),
                  recovery=(stations, T), kind="reduced", reduction=red)


def _superelement(robot: Robot, ln: str, M: pin.SE3, ends: list[FloatArray], brk: list[float],
                  where: str) -> Beam:
    """A link whose 12x12 K and M come from a file, in the link's URDF frame."""
    from pinflex.core.elements.superelement import check_superelement
    from pinflex.io.matrices import load_superelement

    spec = robot.flex.links[ln]
    if len(brk) > 2:
        raise ModelError(
            f"{where}: a super-element has two nodes, but the link has an attachment between "
            f"its ends"
        )
    K, Mm = load_superelement(spec.superelement, robot.flex.base_dir)
    K = np.asarray(K, dtype=float)
    Mm = np.asarray(Mm, dtype=float)
    src = f"{where}.superelement ({spec.superelement})"
    e_local = [M.rotation.T @ (e - M.translation) for e in ends]
    n_int = 0
    if K.shape == Mm.shape and K.ndim == 2 and K.shape[0] > 12 and K.shape[0] == K.shape[1]:
        # Craig-Bampton: the 12 end DOFs first, then internal modal coordinates.
        n_int = K.shape[0] - 12
        for A, what in ((K, "K"), (Mm, "M")):
            if not np.allclose(A, A.T, rtol=1e-8, atol=1e-8 * np.abs(A).max()):
                raise ModelError(f"{src}: {what} is not symmetric")
        check_superelement(K[:12, :12], Mm[:12, :12], e_local[0], e_local[1], src)
        if np.linalg.eigvalsh(Mm)[0] <= 1e-12 * np.abs(Mm).max():
            raise ModelError(f"{src}: M is not positive definite")
    else:
        check_superelement(K, Mm, e_local[0], e_local[1], src)
    sec = Section(1.0, 1.0, 1.0, 1.0, shape="superelement")
    mat = Material(1.0, 1.0, 1.0, "superelement")
    return Beam(ln, np.array(ends), sec, mat, "superelement", M.rotation[:, 2].copy(),
                M.rotation[:, 0].copy(), "consistent", local_K=K, local_M=Mm,
                axes=M.rotation.T.copy(), n_internal=n_int, kind="superelement")


def _auto_section(robot: Robot, ln: str, M: pin.SE3, ends: list[FloatArray], z_ref: FloatArray,
                  x_ref: FloatArray, where: str, mids: list[float] | None = None,
                  nu: float = 0.3) -> tuple[Section, ...]:
    """The section(s) of a link from its collision primitive, or cut from its mesh.

    A cylinder or box collision gives one section; a mesh collision (or, without one, a
    mesh visual) is cut by :func:`pinflex.io.mesh_sections.mesh_sections`, one section
    per element unless the link is prismatic.
    """
    li = robot.urdf.links[ln]
    col = li.collision
    if col is None or col[0] == "mesh":
        return _mesh_section(robot, ln, M, ends, z_ref, x_ref, where, mids or [], nu)
    kind, size, H = col
    if kind == "cylinder":
        return (describe(circle(size[0], where=f"{where}.section (auto, collision cylinder)"),
                         "collision cylinder"),)
    if kind == "box":
        R = local_axes(ends[0][None], ends[1][None], np.stack([z_ref, x_ref])[None])[0]
        axes_world = M.rotation @ H[:3, :3]
        ext = [float(np.sum(np.abs(R[k] @ axes_world) * np.array(size))) for k in (1, 2)]
        return (describe(rectangle(ext[0], ext[1],
                                   where=f"{where}.section (auto, collision box)"),
                         "collision box"),)
    raise ConfigError(
        f'{where}: section = "auto" needs a collision cylinder, box or mesh; the link has a '
        f"{kind}: give the section explicitly"
    )


def _mesh_section(robot: Robot, ln: str, M: pin.SE3, ends: list[FloatArray], z_ref: FloatArray,
                  x_ref: FloatArray, where: str, mids: list[float],
                  nu: float) -> tuple[Section, ...]:
    from pinflex.io.mesh_sections import mesh_sections

    li = robot.urdf.links[ln]
    meshes = [g for g in li.collisions if g.kind == "mesh"] or (
        [] if li.collisions else [g for g in li.visuals if g.kind == "mesh"])
    if not meshes:
        raise ConfigError(
            f'{where}: section = "auto" but the link has no collision (or visual) cylinder, '
            f"box or mesh"
        )
    g = meshes[0]
    if g.mesh is None:
        raise ConfigError(
            f'{where}: section = "auto": mesh {g.filename!r} of {robot.urdf.path.name} is '
            f"skipped ({g.missing})"
        )
    if len(meshes) > 1:
        log.warning("%s: the link has %d meshes; the section is cut from the first, %s",
                    where, len(meshes), g.mesh.name)
    # the beam is built in the link frame (M is the identity there)
    R, t = M.rotation, M.translation
    origin = np.eye(4)
    origin[:3, :3], origin[:3, 3] = R @ g.origin[:3, :3], R @ g.origin[:3, 3] + t
    cache = cast("dict[object, object]", robot.cache.setdefault("mesh_cuts", {}))
    return mesh_sections(g.mesh, origin, g.size, ends, z_ref, x_ref, mids, nu, where, cache)
