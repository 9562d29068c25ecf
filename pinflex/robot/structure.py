"""A robot at a configuration turned into its structural model.

From a :class:`~pinflex.robot.robot.Robot` to a :class:`~pinflex.core.structure.Structure`.

The robot is a loaded one; the structure is in world coordinates at that pose.

* Links joined by fixed joints are one rigid body; the root's group is the ground.
* A chain of moving joints through links with no mass whose joints share one point is
  one compound joint (two revolutes: U, three: S, revolute + prismatic on one axis: C).
* A flexible link becomes a beam between its two attachment points (parent joint
  origin and the one other joint or closure frame on it), or the ``ends`` of flex.toml;
  other attachments hang on the beam through nodes placed at their projections.
* Joint axes are the columns of Pinocchio's joint Jacobian in LOCAL_WORLD_ALIGNED.
"""

from __future__ import annotations

import logging
from collections.abc import MutableMapping
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.assembly.links import beam_axes, local_link_matrices
from pinflex.core.elements.beam import local_axes
from pinflex.core.families import craig_bampton_family, reduction_of
from pinflex.core.inertia import Inertia
from pinflex.core.joints import offset_rows
from pinflex.core.reduction import craig_bampton
from pinflex.core.sections import Material, Section, circle, describe, rectangle
from pinflex.core.structure import GROUND, Attachment, Beam, Closure, Joint, RigidBody, Structure
from pinflex.errors import ConfigError, ModelError
from pinflex.options import AUTO, LOCKED, Options
from pinflex.robot.robot import Robot
from pinflex.robot.sizes import check_link_memory

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

MASSLESS = 1e-12  # [kg]
_KIND = {"revolute": "R", "continuous": "R", "prismatic": "P", "floating": "free",
         "planar": "planar", "fixed": "fixed", "SPHERICAL": "S", "FREEFLYER": "free",
         "PLANAR": "planar", "TRANSLATION": "T"}


@dataclass(frozen=True)
class _EffJoint:
    members: tuple[str, ...]
    parent_link: str
    child_link: str


def _groups(robot: Robot, flexible: set[str]) -> dict[str, str]:
    """Rigid link -> name of its rigid group (the group's top link); flexible -> itself."""
    info = robot.urdf
    parent_of = {j.child: j for j in info.joints.values()}
    out: dict[str, str] = {}

    def top(link: str) -> str:
        if link in out:
            return out[link]
        j = parent_of.get(link)
        if link in flexible or j is None or j.type != "fixed" or j.parent in flexible:
            out[link] = link
        else:
            out[link] = top(j.parent)
        return out[link]

    for ln in info.links:
        top(ln)
    return out


def link_body(robot: Robot, link: str) -> str:
    """The structural body a URDF link belongs to: its rigid group, itself, or the ground."""
    flexible = {n for n, sp in robot.flex.links.items() if not sp.rigid}
    group = _groups(robot, flexible)
    g = group[link]
    return GROUND if g == group[robot.urdf.root] else g


def _effective_joints(robot: Robot, flexible: set[str], points: dict[str, FloatArray],
                      scale: float) -> list[_EffJoint]:
    info = robot.urdf
    children: dict[str, list[str]] = {}
    for j in info.joints.values():
        children.setdefault(j.parent, []).append(j.name)
    closure_links = {robot.frame_link[n] for a, b, _ in robot.closures.pairs for n in (a, b)}

    def massless_point(link: str, via: str) -> bool:
        kids = children.get(link, [])
        if (link in flexible or link in closure_links or link == info.root
                or info.links[link].mass > MASSLESS or len(kids) != 1):
            return False
        k = info.joints[kids[0]]
        return (k.type != "fixed" and info.joints[via].type != "fixed"
                and bool(np.linalg.norm(points[k.name] - points[via]) <= 1e-9 * scale))

    absorbed: set[str] = set()
    out = []
    for j in info.joints.values():
        if j.name in absorbed:
            continue
        if info.joints[j.name].type != "fixed":
            pj = next((x for x in info.joints.values() if x.child == j.parent), None)
            if pj is not None and massless_point(j.parent, pj.name):
                continue  # starts inside a chain; handled from the chain's first joint
        members = [j.name]
        child = j.child
        while massless_point(child, members[-1]):
            nxt = children[child][0]
            members.append(nxt)
            absorbed.add(nxt)
            child = info.joints[nxt].child
        out.append(_EffJoint(tuple(members), j.parent, child))
    return out


def _kind(robot: Robot, members: tuple[str, ...]) -> str:
    ks = []
    for m in members:
        t = robot.closures.replace.get(m) or robot.urdf.joints[m].type
        ks.append(_KIND.get(t, t))
    if len(ks) == 1:
        return ks[0]
    s = "".join(ks)
    return {"RR": "U", "RRR": "S", "RP": "C", "PR": "C"}.get(s, s)


def structure_at(robot: Robot, q: FloatArray, opts: Options | None = None) -> Structure:
    """Build the structural model of ``robot`` at configuration ``q``.

    Args:
        robot: the loaded robot.
        q: (nq,) Pinocchio configuration (loops closed).
        opts: overrides of flex.toml.

    Raises:
        ConfigError, ModelError: what cannot be modelled, naming the link or frame.
    """
    opts = opts or Options()
    model, fx, info = robot.model, robot.flex, robot.urdf
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    flexible = {n for n, s in fx.links.items() if not s.rigid}
    ids = cast("tuple[dict[str, int], dict[str, int]] | None", robot.cache.get("frame_ids"))
    if ids is None:
        body_ids = {ln: model.getFrameId(ln, pin.FrameType.BODY) for ln in info.links}
        joint_ids = {jn: robot.frame_id(jn, f"joint {jn}") for jn in info.joints}
        ids = robot.cache["frame_ids"] = (body_ids, joint_ids)
    body_ids, joint_ids = ids
    nf = len(model.frames)
    oMf = {ln: data.oMf[fid] if fid < nf else None for ln, fid in body_ids.items()}
    points = {jn: data.oMf[fid].translation.copy() for jn, fid in joint_ids.items()}
    # Where each joint sits on its parent link: the joint's origin before its own motion.
    # It differs from ``points`` (on the child side) only for joints that translate.
    origins = dict(points)
    sliding = cast("list[int] | None", robot.cache.get("sliding"))
    if sliding is None:
        kinds = ("prismatic", "floating", "planar", "FREEFLYER", "PLANAR", "TRANSLATION")
        sliding = [robot.joint_id(jn) for jn, ji in info.joints.items()
                   if (robot.closures.replace.get(jn) or ji.type) in kinds]
        robot.cache["sliding"] = sliding
    for jid in sliding:
        origins[model.names[jid]] = (
            data.oMi[model.parents[jid]] * model.jointPlacements[jid]).translation
    allp = np.array(list(points.values()) or [np.zeros(3)])
    scale = max(float(np.linalg.norm(allp.max(0) - allp.min(0))), 1e-3)
    # What does not change with the pose (groups, compound joints) is found once.
    topo = cast("tuple[dict[str, str], list[_EffJoint]] | None", robot.cache.get("topology"))
    if topo is None:
        group = _groups(robot, flexible)
        topo = (group, _effective_joints(robot, flexible, origins, scale))
        robot.cache["topology"] = topo
    group, eff = topo
    ground = group[info.root]

    def body(link: str) -> str:
        g = group[link]
        return GROUND if g == ground else g

    extra = opts.joint_stiffness
    for jn in extra:
        if not model.existJointName(jn):
            raise ConfigError(f"stiffness: {jn!r} is not a moving joint of {info.path.name}")
    joints: list[Joint] = []
    actuated_joints = set(robot.actuated)
    for e in eff:
        pb, cb = body(e.parent_link), body(e.child_link)
        if pb == cb:
            continue  # fixed joint inside a rigid group
        p_parent = origins[e.members[0]]
        p = points[e.members[-1]]  # the child side: joint axes are given there
        cols, stiff = [], []
        actuated = False
        for m in e.members:
            if info.joints[m].type == "fixed":
                continue
            iv, nv = _velocity_slice(robot, m)
            # data.J is the world-frame Jacobian (velocities at the world origin): shift
            # its columns to the joint point p, world axes (LOCAL_WORLD_ALIGNED).
            Jc = offset_rows(p, data.J[:, iv : iv + nv])
            if m in actuated_joints:
                actuated = True
                k = extra.get(m, fx.actuators.get(m, LOCKED))  # locked unless given
                if k == LOCKED:
                    continue  # 0 is no stiffness (free), never locked
            else:
                k = extra.get(m, fx.joint_stiffness.get(m, 0.0))
                if k == LOCKED:
                    continue  # a passive joint locked by the caller
            cols.append(Jc)
            stiff += [k] * nv
        axes = np.hstack(cols) if cols else np.zeros((6, 0))
        kind = _kind(robot, e.members)
        if actuated and axes.shape[1] == 0:
            kind = "locked " + kind
        joints.append(Joint("+".join(e.members), Attachment(pb, p_parent.copy()),
                            Attachment(cb, p.copy()), axes, np.array(stiff, dtype=float), kind,
                            actuated, e.members))
    used = {j.child.body for j in joints}
    rigid = []
    in_group: dict[str, list[str]] = {}
    for ln, gg in group.items():
        in_group.setdefault(gg, []).append(ln)
    for g in sorted(in_group):
        if g == ground or g in flexible or g not in used:
            continue
        parts = []
        for ln in in_group[g]:
            li = info.links[ln]
            if li.mass <= 0.0:
                continue
            Mf = oMf[ln]
            if Mf is None:  # never drop a mass silently
                raise ModelError(f"{info.path.name}: link {ln!r} carries {li.mass:g} kg but has no "
                                 f"frame in the Pinocchio model: its mass cannot be placed")
            R, t = Mf.rotation, Mf.translation
            parts.append(Inertia(ln, li.mass, R @ li.com + t, R @ li.inertia @ R.T))
        rigid.append(RigidBody(g, cast(pin.SE3, oMf[g]).translation.copy(), tuple(parts)))
    attach: dict[str, list[tuple[str, FloatArray]]] = {n: [] for n in flexible}
    for j in joints:
        for _role, att in (("parent", j.parent), ("child", j.child)):
            if att.body in attach:
                attach[att.body].append((f"joint {j.name}", att.point))
    closures = []
    for a, b, kind in robot.closures.pairs:
        atts = []
        for n in (a, b):
            M = data.oMf[robot.frame_id(n, "closure")]
            bn = body(robot.frame_link[n])
            atts.append(Attachment(bn, M.translation.copy()))
            if bn in attach:
                attach[bn].append((f"closure frame {n}", M.translation.copy()))
        closures.append(Closure(f"[{a}, {b}]", atts[0], atts[1], kind))
    beams = []
    for ln in sorted(flexible):
        if ln not in used:
            raise ModelError(f"{fx.source}: links.{ln} is not attached to the robot's tree")
        beams.append(_placed_beam(robot, ln, oMf[ln], attach[ln], data, opts, scale))
    return Structure(tuple(beams), tuple(rigid), tuple(joints), tuple(closures), robot.name)


def _velocity_slice(robot: Robot, joint: str) -> tuple[int, int]:
    """(first velocity index, number of velocities) of a moving joint (cached)."""
    key = ("velocity slice", joint)
    sl = cast("tuple[int, int] | None", robot.cache.get(key))
    if sl is None:
        jm = robot.model.joints[robot.joint_id(joint)]
        sl = robot.cache[key] = (int(jm.idx_v), int(jm.nv))
    return sl


def _placed_beam(robot: Robot, ln: str, M: pin.SE3, atts: list[tuple[str, FloatArray]],
                 data: pin.Data, opts: Options, scale: float) -> Beam:
    """The beam of link ``ln`` at the pose: built once in the link's frame, then placed.

    A flexible link's attachments are fixed in its own frame, so its stations, section,
    local matrices and any reduction do not depend on the pose.
    """
    key = ("beam", ln, opts.beam, opts.elements, opts.lumped, opts.reduce_key)
    local = cast("Beam | None", robot.cache.get(key))
    if local is None:
        ident = pin.SE3.Identity()
        R, t = M.rotation, M.translation
        atts_local = [(n, R.T @ (p - t)) for n, p in atts]
        ends_local = None
        spec = robot.flex.links[ln]
        if spec.ends is not None:
            ends_local = [R.T @ (data.oMf[robot.frame_id(e, "ends")].translation - t)
                          for e in spec.ends]
        local = _beam(robot, ln, ident, atts_local, data, opts, scale, ends_local)
        if local.kind == "elements":  # its matrices in its own axes, built once
            Kl, Ml = local_link_matrices(local)
            local = replace(local, local_K=Kl, local_M=Ml)
        robot.cache[key] = local
    R, t = M.rotation, M.translation
    return replace(
        local,
        nodes=local.nodes @ R.T + t,
        z_ref=R @ local.z_ref,
        x_ref=R @ local.x_ref,
        axes=None if local.axes is None else local.axes @ R.T,
    )


def _beam(robot: Robot, ln: str, M: pin.SE3, atts: list[tuple[str, FloatArray]],
          data: pin.Data, opts: Options, scale: float,
          ends_given: list[FloatArray] | None = None) -> Beam:
    fx = robot.flex
    spec = fx.links[ln]
    where = f"{fx.source}: links.{ln}"
    tol = 1e-9 * scale
    if spec.ends is not None:
        if ends_given is not None:
            ends = [np.asarray(e, dtype=float) for e in ends_given]
        else:
            ends = [data.oMf[robot.frame_id(e, f"{where}.ends")].translation.copy()
                    for e in spec.ends]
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
    stations = [0.0]
    for a, b in zip(brk[:-1], brk[1:], strict=True):
        k = max(1, int(round(n_el * (b - a) / L)))
        stations += list(np.linspace(a, b, k + 1)[1:])
    nodes = ends[0][None, :] + np.array(stations)[:, None] * axis[None, :]
    check_link_memory(6 * len(stations), where)  # before the link's matrices are built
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
    if opts.reduce is not False and kind == "elements":
        bn = [int(np.argmin(np.abs(np.array(stations) - b))) for b in brk]
        if opts.reduce == AUTO:
            beam = reduce_beam_auto(beam, bn, robot.cache)
        else:
            beam = reduce_beam(beam, bn, int(opts.reduce))  # type: ignore[arg-type]
    return beam


def reduce_beam(beam: Beam, boundary_nodes: list[int], n_modes: int) -> Beam:
    """Craig-Bampton reduction of a meshed beam onto some of its nodes.

    The reduction is done in the beam's local axes, where the matrices do not depend on
    the pose, and cached; the reduced link keeps ``n_modes`` fixed-interface modes as
    internal coordinates and a recovery matrix for the full mesh.

    Args:
        beam: a beam of kind "elements".
        boundary_nodes: indices of the nodes kept (ends and attachment nodes).
        n_modes: number of fixed-interface modes kept (capped by the interior size).
    """
    bn = sorted(set(boundary_nodes))
    m = beam.nodes.shape[0]
    interior = 6 * (m - len(bn))
    if interior == 0:
        return beam
    k = max(0, min(int(n_modes), interior - 1))
    Kl, Ml = local_link_matrices(beam)
    stations = np.linalg.norm(beam.nodes - beam.nodes[0], axis=1)
    dofs = [6 * i + d for i in bn for d in range(6)]
    Kr, Mr, T = craig_bampton(Kl, Ml, dofs, k)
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
    Kl, Ml = local_link_matrices(beam)
    stations = np.linalg.norm(beam.nodes - beam.nodes[0], axis=1)
    dofs = [6 * i + d for i in bn for d in range(6)]
    Kr, Mr, T, red = craig_bampton_family(Kl, Ml, dofs, cache)
    return replace(beam, nodes=beam.nodes[bn].copy(), local_K=Kr, local_M=Mr,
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
