"""Visuals of a robot built from Pinocchio objects or MJCF: from its visual GeometryModel.

A robot loaded from a URDF draws its ``<visual>`` elements (:func:`read_visuals`); one
built with :func:`pinflex.from_pinocchio` (or from an MJCF file) has no URDF to read and
draws the geometry objects of its Pinocchio visual model instead.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from pinflex.robot.robot import Robot
from pinflex.viz.visuals import GREY, Visual, read_visuals


def robot_visuals(robot: Robot) -> tuple[dict[str, list[Visual]], list[str]]:
    """{link: visuals} and warnings: the URDF's visuals, or the Pinocchio visual model's."""
    gm = robot.visual_model
    if gm is None:
        p = robot.urdf.path
        if p.suffix.lower() == ".urdf" and p.is_file():
            return read_visuals(p, robot.package_dir, robot.urdf.package_path)
        return {}, [f"{robot.name}: no visual geometry (no URDF, no visual_model): "
                    f"only the flexible links are drawn"]
    model = robot.model
    out: dict[str, list[Visual]] = {}
    warnings: list[str] = []
    for k, go in enumerate(gm.geometryObjects):
        fid = int(go.parentFrame)
        f = model.frames[fid]
        while f.type != pin.FrameType.BODY and fid != 0:
            fid = int(f.parentFrame)
            f = model.frames[fid]
        link = f.name if f.type == pin.FrameType.BODY else robot.urdf.root
        F = f.placement if f.type == pin.FrameType.BODY else pin.SE3.Identity()
        H = (F.inverse() * go.placement).homogeneous
        c = np.asarray(go.meshColor, dtype=float).reshape(-1)
        rgba = (float(c[0]), float(c[1]), float(c[2]), float(c[3])) if c.size == 4 else GREY
        g = go.geometry
        kind = type(g).__name__
        name = f"{link}_{k}"
        if kind == "Box":
            out.setdefault(link, []).append(
                Visual(name, link, "box", tuple(2.0 * float(v) for v in g.halfSide), H, rgba))
        elif kind == "Cylinder":
            out.setdefault(link, []).append(Visual(
                name, link, "cylinder", (float(g.radius), 2.0 * float(g.halfLength)), H, rgba))
        elif kind == "Sphere":
            out.setdefault(link, []).append(
                Visual(name, link, "sphere", (float(g.radius),), H, rgba))
        elif go.meshPath and Path(go.meshPath).is_file():
            scale = tuple(float(s) for s in np.asarray(go.meshScale).reshape(-1)[:3])
            out.setdefault(link, []).append(
                Visual(name, link, "mesh", scale, H, rgba, Path(go.meshPath)))
        else:
            warnings.append(f"{robot.name}: geometry {go.name!r} ({kind}) is not drawn")
    return out, warnings
