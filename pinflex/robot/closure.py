"""The loop-closure residual of a robot and its Jacobian, from Pinocchio's kinematics.

Per closure ``[a, b]``: the position gap ``p_b - p_a`` [m] and, for a 6d closure, the
rotation gap ``R_a log3(R_a^T R_b)`` [rad]; its Jacobian is the difference of the two
frames' Jacobians in LOCAL_WORLD_ALIGNED. The closures' frame ids and rows are found
once per Robot (``robot.cache``); a pose places only the closure frames. Both are given
for many configurations at once (the closure Newton of a map's poses,
:mod:`pinflex.robot.newton`).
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
    """The closures as index arrays, and their residual and its Jacobian.

    Attributes:
        names: ``"[a, b]"`` per closure.
        fa: frame id of side a per closure. fb: of side b.
        rotations: indices of the 6d closures.
        rows: of the closures' stacked ``[dp; dr]`` (6 per closure), those of the residual.
        position_rows: (nc, 3) where each closure's ``dp`` is in the residual.
        rotation_rows: (n6, 3) where each 6d closure's ``dr`` is.
        six: per closure, whether it is 6d (its rotation gap is in the residual).
    """

    names: tuple[str, ...]
    fa: tuple[int, ...]
    fb: tuple[int, ...]
    rotations: tuple[int, ...]
    rows: NDArray[np.intp]
    position_rows: NDArray[np.intp]
    rotation_rows: NDArray[np.intp]
    six: tuple[bool, ...]

    def residuals(self, model: pin.Model, data: pin.Data, Q: FloatArray) -> FloatArray:
        """(k, m) the closures' residual at each configuration of ``Q`` (k, nq).

        ``data`` is left with the kinematics of the last one (forward kinematics, the
        closure frames placed). The rotation gap ``R_a log3(R_a^T R_b)`` is computed as
        ``log3(R_b R_a^T)``, the same vector.
        """
        k = len(Q)
        if not self.names:
            for i in range(k):  # by index: iterating an array ends in an IndexError
                pin.forwardKinematics(model, data, Q[i])
            return np.empty((k, 0))
        place, fa, fb = pin.updateFramePlacement, self.fa, self.fb
        if not self.rotations:  # the rows are the position gaps, in order
            ta: list[FloatArray] = []
            tb: list[FloatArray] = []
            for i in range(k):
                pin.forwardKinematics(model, data, Q[i])
                ta += [place(model, data, f).translation for f in fa]
                tb += [place(model, data, f).translation for f in fb]
            return cast("FloatArray", (np.array(tb) - np.array(ta)).reshape(k, -1))
        six = self.six
        parts: list[FloatArray] = []
        for i in range(k):
            pin.forwardKinematics(model, data, Q[i])
            for a, b, rotation in zip(fa, fb, six, strict=True):
                Ma, Mb = place(model, data, a), place(model, data, b)
                parts.append(Mb.translation - Ma.translation)
                if rotation:
                    parts.append(pin.log3(Mb.rotation @ Ma.rotation.T))
        return cast("FloatArray", np.concatenate(parts).reshape(k, -1))

    def jacobians(self, model: pin.Model, data: pin.Data, Q: FloatArray,
                  columns: NDArray[np.intp] | None = None) -> FloatArray:
        """(k, m, nv) the Jacobians of :meth:`residuals` at each configuration of ``Q``.

        ``data`` is left with the joint Jacobians (and kinematics) of the last one; only
        the velocities ``columns`` (k, m, columns.size) if given.
        """
        k, nc = len(Q), len(self.names)
        cols = np.arange(model.nv) if columns is None else columns
        if not nc:
            for i in range(k):  # data as :meth:`residuals` leaves it, Jacobians included
                pin.computeJointJacobians(model, data, Q[i])
            return np.zeros((k, 0, cols.size))
        frame_jacobian, lwa = pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        frames = self.fb + self.fa
        Js: list[FloatArray] = []
        for i in range(k):
            pin.computeJointJacobians(model, data, Q[i])  # and the forward kinematics
            Js += [frame_jacobian(model, data, f, lwa) for f in frames]
        J = np.array(Js).reshape(k, 2, 6 * nc, model.nv)
        return cast("FloatArray", (J[:, 0] - J[:, 1])[:, self.rows[:, None], cols])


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
                np.array(rot, dtype=np.intp).reshape(-1, 3),
                tuple(kind != "3d" for _, _, kind in pairs))
    robot.cache["closure rows"] = out
    return out


def closure_gaps(robot: Robot, r: FloatArray) -> list[tuple[str, float, float]]:
    """Per closure of a residual ``r`` of :meth:`Loops.residuals`: (name, gap [m], [rad]).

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
