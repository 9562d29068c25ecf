"""What a model is made of, before a number is trusted: the report of ``pinflex check``.

Built from the structural model at the default pose (flex.toml's ``analysis.pose``, else
the actuated joints at 0): every flexible link (length, ends, local axes, section and where
it came from, elements, beam kind, the mass of its section and the URDF's), every rigid
body, the joints and closures, the actuators, and the number of zero-stiffness motions.
Likely mistakes are warnings (:func:`model_report` returns them in ``"warnings"``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from pinflex.core.assembly import assemble, beam_axes
from pinflex.core.structure import Beam, Structure
from pinflex.errors import AnalysisError
from pinflex.options import LOCKED, Options, make_options
from pinflex.robot.limits import outside_limits
from pinflex.robot.pose import solve_pose
from pinflex.robot.robot import Robot
from pinflex.robot.sizes import check_memory
from pinflex.robot.structure import check_elastic, structure_at

#: A section mass this far from the URDF inertial mass (relative to it) is a warning.
MASS_MISMATCH = 0.25
#: A rigid body this many times heavier than the heaviest flexible link is a warning.
HEAVY_BODY = 1e4


def _vec(v: Any) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=float).ravel()]


def _link(robot: Robot, b: Beam, opts: Options) -> dict[str, Any]:
    fx = robot.flex
    spec = fx.links[b.name]
    L = float(np.linalg.norm(b.nodes[-1] - b.nodes[0]))
    urdf_mass = float(robot.urdf.links[b.name].mass)
    out: dict[str, Any] = {
        "name": b.name,
        "length": L,
        "ends": [_vec(b.nodes[0]), _vec(b.nodes[-1])],
        "axes": [_vec(r) for r in beam_axes(b)],  # rows: local x, y, z in world axes
        "urdf_mass": urdf_mass,
    }
    if b.kind == "superelement":
        t = np.zeros(b.local_M.shape[0] if b.local_M is not None else 12)
        t[[0, 6]] = 1.0  # a unit translation of both ends: its kinetic mass is the link's
        out.update(section=None, elements=None, beam="superelement", mass=None,
                   mass_used=float(t @ b.local_M @ t) if b.local_M is not None else None,
                   source=f"superelement {spec.superelement}")
        return out
    sec = b.section
    theory = opts.beam or spec.beam or fx.beam
    elements = 1 if theory == "continuous" else (opts.elements or spec.elements or fx.elements)
    nominal = fx.materials[spec.material].rho if spec.material else b.material.rho
    out.update(
        section={"A": sec.A, "Iy": sec.Iy, "Iz": sec.Iz, "J": sec.J,
                 "source": sec.source or sec.shape},
        elements=int(elements),
        beam=theory if theory == "continuous" else b.theory,
        kind=b.kind,
        material=spec.material,
        mass=float(nominal * sec.A * L),  # the section's own mass: rho A L
        mass_model=spec.mass,
        mass_used=float(b.material.rho * sec.A * L),  # what the analysis uses
    )
    return out


def _bodies(s: Structure) -> list[dict[str, Any]]:
    out = []
    for r in s.rigid:
        m = r.mass
        com = (sum(p.mass * p.com for p in r.parts) / m) if m > 0 else r.reference
        out.append({"name": r.name, "links": [p.name for p in r.parts], "mass": m,
                    "com": _vec(com)})
    return out


def _actuator(robot: Robot, jn: str, opts: Options) -> dict[str, Any]:
    k = opts.joint_stiffness.get(jn, robot.flex.actuators.get(jn, LOCKED))
    return {"name": jn, "locked": k == LOCKED, "stiffness": None if k == LOCKED else float(k)}


def model_report(robot: Robot, options: Options | Mapping[str, Any] | None = None
                 ) -> dict[str, Any]:
    """The model at its default pose, as a JSON-ready dict (SI units).

    Keys: ``robot``, ``pose``, ``links`` (flexible), ``bodies`` (rigid), ``joints``,
    ``closures``, ``actuators``, ``mechanism_modes``, ``warnings`` (one line each).

    ``options``: an :class:`~pinflex.options.Options` or a mapping of its fields.

    Raises:
        PinflexError: the model cannot be built (an open loop, a bad link, ...).
    """
    opts = make_options(options)
    pose = solve_pose(robot)
    s = structure_at(robot, pose.q, opts)
    check_memory(s, robot.name)
    links = [_link(robot, b, opts) for b in s.beams]
    bodies = _bodies(s)
    joints = [{"name": j.name, "type": j.kind, "parent": j.parent.body, "child": j.child.body,
               "actuated": bool(j.actuated), "stiffness": _vec(j.stiffness)}
              for j in s.joints]
    closures = [{"name": c.name, "type": c.kind, "bodies": [c.a.body, c.b.body]}
                for c in s.closures]
    actuators = [_actuator(robot, jn, opts) for jn in robot.actuated]
    warnings = []
    dofs: int | None = None
    mechanisms: int | None = None
    try:
        check_elastic(robot, s)
        a = assemble(s, opts.formulation)
        dofs, mechanisms = int(a.n), int(a.mechanisms.shape[1])
    except AnalysisError as exc:  # nothing elastic: still a model to report
        warnings.append(str(exc))
    for ln in links:
        m, mu = ln.get("mass"), ln["urdf_mass"]
        if (m is not None and mu > 0 and ln.get("mass_model") != "urdf"  # urdf: chosen
                and abs(m - mu) > MASS_MISMATCH * mu):
            warnings.append(
                f"link {ln['name']}: the section's mass rho*A*L = {m:.4g} kg differs from the "
                f"URDF inertial mass {mu:.4g} kg by {100 * abs(m - mu) / mu:.0f} % (a wrong "
                f"section or density?)")
    flex_mass = max((ln["mass_used"] or 0.0 for ln in links), default=0.0)
    for b in bodies:
        if flex_mass > 0 and b["mass"] > HEAVY_BODY * flex_mass:
            warnings.append(
                f"body {b['name']}: {b['mass']:.4g} kg is {b['mass'] / flex_mass:.3g} times the "
                f"heaviest flexible link ({flex_mass:.4g} kg): check the URDF inertials")
    for msg in outside_limits(robot, pose.q):
        warnings.append(f"pose {pose.name!r}: {msg}")
    return {
        "robot": robot.name,
        "pose": pose.name,
        "actuator_values": dict(pose.actuated),
        "links": links,
        "bodies": bodies,
        "joints": joints,
        "closures": closures,
        "actuators": actuators,
        "dofs": dofs,
        "mechanism_modes": mechanisms,
        "warnings": warnings,
    }


def report_text(rep: dict[str, Any]) -> str:
    """The report as a table a person reads."""
    if rep["dofs"] is None:
        out = [f"{rep['robot']}  pose {rep['pose']}  nothing elastic"]
    else:
        out = [f"{rep['robot']}  pose {rep['pose']}  {rep['dofs']} DOFs  "
               f"{rep['mechanism_modes']} zero-stiffness motion(s)"]
    out.append(f"flexible links ({len(rep['links'])}):")
    for ln in rep["links"]:
        sec = ln["section"]
        if sec is None:
            out.append(f"  {ln['name']}: L {ln['length']:.4g} m, {ln['source']}, "
                       f"URDF mass {ln['urdf_mass']:.4g} kg")
            continue
        out.append(
            f"  {ln['name']}: L {ln['length']:.4g} m, {ln['beam']}, {ln['elements']} el., "
            f"A {sec['A']:.4g} m^2, Iy {sec['Iy']:.4g}, Iz {sec['Iz']:.4g}, J {sec['J']:.4g} m^4 "
            f"({sec['source']}); mass {ln['mass']:.4g} kg (section), {ln['urdf_mass']:.4g} kg "
            f"(URDF), {ln['mass_used']:.4g} kg used")
        ax = ln["axes"]
        out.append(f"      ends {np.round(ln['ends'][0], 6).tolist()} -> "
                   f"{np.round(ln['ends'][1], 6).tolist()} m; local y {np.round(ax[1], 4).tolist()}"
                   f", z {np.round(ax[2], 4).tolist()}")
    out.append(f"rigid bodies ({len(rep['bodies'])}):")
    for b in rep["bodies"]:
        out.append(f"  {b['name']}: {b['mass']:.4g} kg at {np.round(b['com'], 6).tolist()} m "
                   f"(links {', '.join(b['links']) or 'none'})")
    out.append(f"joints ({len(rep['joints'])}):")
    for j in rep["joints"]:
        tag = " actuated" if j["actuated"] else ""
        k = f" k {', '.join(f'{v:.4g}' for v in j['stiffness'])}" if j["stiffness"] else ""
        out.append(f"  {j['name']}: {j['type']}{tag} {j['parent']} -> {j['child']}{k}")
    out.append(f"closures ({len(rep['closures'])}):")
    for c in rep["closures"]:
        out.append(f"  {c['name']}: {c['type']} ({c['bodies'][0]} - {c['bodies'][1]})")
    out.append(f"actuators ({len(rep['actuators'])}):")
    for a in rep["actuators"]:
        state = "locked" if a["locked"] else f"stiffness {a['stiffness']:.4g}"
        out.append(f"  {a['name']}: {state}")
    return "\n".join(out)
