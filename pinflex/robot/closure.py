"""The loop-closure residual of a robot and its Jacobian, from Pinocchio's kinematics.

Per closure ``[a, b]``: the position gap ``p_b - p_a`` [m] and, for a 6d closure, the
rotation gap ``R_a log3(R_a^T R_b)`` [rad]; its Jacobian is the difference of the two
frames' Jacobians in LOCAL_WORLD_ALIGNED. The closures' frame ids and rows are found
once per Robot (``robot.cache``); a pose places only the closure frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Loops:
    """The closures as index arrays.

    Attributes:
        names: ``"[a, b]"`` per closure.
        fa: frame id of side a per closure. fb: of side b.
        rotations: indices of the 6d closures.
        rows: of the closures' stacked ``[dp; dr]`` (6 per closure), those of the residual.
        position_rows: (nc, 3) where each closure's ``dp`` is in the residual.
        rotation_rows: (n6, 3) where each 6d closure's ``dr`` is.
    """

    names: tuple[str, ...]
    fa: tuple[int, ...]
    fb: tuple[int, ...]
    rotations: tuple[int, ...]
    rows: NDArray[np.intp]
    position_rows: NDArray[np.intp]
    rotation_rows: NDArray[np.intp]


def loops(robot: Robot) -> Loops:
    """The robot's :class:`Loops` (found once)."""
    found = cast("Loops | None", robot.cache.get("closure rows"))
    if found is not None:
        return found
    pairs = robot.closures.pairs
    rows: list[int] = []
    pos: list[list[int]] = []
    rot: list[list[int]] = []
    for k, (_, _, kind) in enumerate(pairs):
        pos.append(list(range(len(rows), len(rows) + 3)))
        if kind != "3d":
            rot.append(list(range(len(rows) + 3, len(rows) + 6)))
        rows += list(range(6 * k, 6 * k + (3 if kind == "3d" else 6)))
    out = Loops(tuple(f"[{a}, {b}]" for a, b, _ in pairs),
                tuple(robot.frame_id(a, "closure") for a, _, _ in pairs),
                tuple(robot.frame_id(b, "closure") for _, b, _ in pairs),
                tuple(k for k, (_, _, kind) in enumerate(pairs) if kind != "3d"),
                np.array(rows, dtype=np.intp), np.array(pos, dtype=np.intp).reshape(-1, 3),
                np.array(rot, dtype=np.intp).reshape(-1, 3))
    robot.cache["closure rows"] = out
    return out


def closure_residual(robot: Robot, data: pin.Data, q: FloatArray) -> FloatArray:
    """(m,) the closures' residual at ``q``; ``data`` is left with the kinematics of ``q``.

    Args:
        robot: the robot.
        data: Pinocchio data (filled: forward kinematics, the closure frames placed).
        q: (nq,) configuration.
    """
    model = robot.model
    lp = loops(robot)
    pin.forwardKinematics(model, data, q)
    r = np.empty(lp.rows.size)
    if not lp.names:
        return r
    Ma = [pin.updateFramePlacement(model, data, f) for f in lp.fa]
    Mb = [pin.updateFramePlacement(model, data, f) for f in lp.fb]
    r[lp.position_rows] = (np.array([M.translation for M in Mb])
                           - np.array([M.translation for M in Ma]))
    for i, k in enumerate(lp.rotations):
        Ra = Ma[k].rotation
        r[lp.rotation_rows[i]] = Ra @ pin.log3(Ra.T @ Mb[k].rotation)
    return r


def closure_jacobian(robot: Robot, data: pin.Data) -> FloatArray:
    """(m, nv) the Jacobian of :func:`closure_residual` where it was last evaluated.

    That is the configuration whose kinematics ``data`` holds; ``data.J`` is left filled.
    """
    model = robot.model
    lp = loops(robot)
    pin.computeJointJacobians(model, data)  # from the forward kinematics in data
    if not lp.names:
        return np.zeros((0, model.nv))
    lwa = pin.LOCAL_WORLD_ALIGNED
    Ja = np.array([pin.getFrameJacobian(model, data, f, lwa) for f in lp.fa])
    Jb = np.array([pin.getFrameJacobian(model, data, f, lwa) for f in lp.fb])
    return cast("FloatArray", (Jb - Ja).reshape(6 * len(lp.names), model.nv)[lp.rows])


def closure_gaps(robot: Robot, r: FloatArray) -> list[tuple[str, float, float]]:
    """Per closure of a residual ``r`` of :func:`closure_residual`: (name, gap [m], [rad]).

    The rotation gap of a 3d closure is 0.
    """
    lp = loops(robot)
    rot = dict(zip(lp.rotations, lp.rotation_rows, strict=True))
    out = []
    for k, name in enumerate(lp.names):
        dp = r[lp.position_rows[k]]
        dr = r[rot[k]] if k in rot else None
        out.append((name, math.sqrt(float(dp.dot(dp))),
                    0.0 if dr is None else math.sqrt(float(dr.dot(dr)))))
    return out
