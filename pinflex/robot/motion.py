"""Results in Pinocchio terms: frame motions of a mode, the mode in joint space, stiffness.

A frame's six displacements are read from the assembled model at the frame's origin on its
body (on a flexible link: the beam node there, through a rigid offset when the frame is
not at a node), and expressed in one of Pinocchio's reference frames:

* ``pin.LOCAL``: at the frame origin, in the frame's axes;
* ``pin.LOCAL_WORLD_ALIGNED``: at the frame origin, in world axes;
* ``pin.WORLD``: the spatial motion at the world origin, in world axes (linear part
  ``v_O = v_p + p x w``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.assembly import Assembly
from pinflex.core.joints import offset_rows
from pinflex.core.solvers.statics import Stiffness
from pinflex.core.structure import Attachment
from pinflex.errors import ConfigError
from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]

REFERENCES = {pin.LOCAL: "LOCAL", pin.LOCAL_WORLD_ALIGNED: "LOCAL_WORLD_ALIGNED",
              pin.WORLD: "WORLD"}


def check_reference(reference: Any) -> Any:
    """A pin.ReferenceFrame among LOCAL, LOCAL_WORLD_ALIGNED, WORLD, or a ConfigError."""
    if reference not in REFERENCES:
        raise ConfigError(f"reference = {reference!r} is unknown; valid: pin.LOCAL, "
                          f"pin.LOCAL_WORLD_ALIGNED, pin.WORLD")
    return reference


def frame_index(robot: Robot, frame: str | int, where: str) -> tuple[int, str]:
    """(id, name) of a Pinocchio frame given by name or id."""
    if isinstance(frame, (int, np.integer)) and not isinstance(frame, bool):
        n = len(robot.model.frames)
        if not 0 <= int(frame) < n:
            raise ConfigError(f"{where}: frame id {frame} does not exist (ids 0 to {n - 1})")
        return int(frame), str(robot.model.frames[int(frame)].name)
    if not isinstance(frame, str):
        raise ConfigError(f"{where}: frame = {frame!r} must be a frame name or id")
    return robot.frame_id(frame, where), frame


def reference_map(M: pin.SE3, reference: Any) -> FloatArray:
    """(6, 6) from [u; theta] at M's origin in world axes to the ``reference`` coordinates."""
    check_reference(reference)
    X = np.eye(6)
    if reference == pin.LOCAL:
        X[:3, :3] = X[3:, 3:] = M.rotation.T
    elif reference == pin.WORLD:
        p = M.translation
        X[:3, 3:] = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    return X


def frame_rows(robot: Robot, a: Assembly, q: FloatArray, frame: str | int,
               reference: Any = pin.LOCAL) -> tuple[FloatArray, pin.SE3, str]:
    """(6, n) map from the generalised coordinates to a frame's motion in ``reference``.

    Returns:
        the rows, the frame's placement oMf at ``q``, and the frame's name.
    """
    from pinflex.analysis import structure_body

    fid, name = frame_index(robot, frame, "frame")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    M = data.oMf[fid]
    body = structure_body(robot, robot.frame_link[name], a)
    rows = a.attachment_rows(Attachment(body, M.translation.copy()))
    return reference_map(M, reference) @ np.asarray(rows), M, name


def joint_space(robot: Robot, a: Assembly, q: FloatArray, x: FloatArray) -> FloatArray:
    """(nv,) Pinocchio joint velocity-space vector of raw displacements ``x`` (a mode).

    The passive coordinates of each joint of the structure are Pinocchio's own
    (its joint Jacobian columns at the child point); a locked actuator gets 0.
    """
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    dq = np.zeros(model.nv)
    lay = a.layout
    for j in a.structure.joints:
        if not j.dof:
            continue
        theta = x[lay.joint_offset[j.name] : lay.joint_offset[j.name] + j.dof]
        p = j.child.point
        k = 0
        tol = 1e-9 * max(1.0, float(np.abs(j.axes).max()))
        for m in j.members:
            if not model.existJointName(m) or m == "universe":
                continue  # a fixed joint
            jm = model.joints[model.getJointId(m)]
            cols = offset_rows(p, data.J[:, jm.idx_v : jm.idx_v + jm.nv])
            if k + jm.nv <= j.dof and np.allclose(cols, j.axes[:, k : k + jm.nv], atol=tol,
                                                  rtol=0.0):
                dq[jm.idx_v : jm.idx_v + jm.nv] = theta[k : k + jm.nv]
                k += jm.nv
    return dq


@dataclass(frozen=True)
class FrameStiffness(Stiffness):
    """:class:`~pinflex.core.solvers.statics.Stiffness` with Pinocchio's reference frames.

    Attributes:
        reference: "LOCAL", "LOCAL_WORLD_ALIGNED" or "WORLD": where and in which axes the
            matrices are (see :mod:`pinflex.robot.motion`).
    """

    reference: str = "LOCAL"

    def motion(self, force: pin.Force) -> pin.Motion:
        """The static deflection under a wrench, both in this stiffness's reference.

        Args:
            force: the wrench [N, N m] as a ``pin.Force`` (linear = force, angular =
                moment, in the same reference as the stiffness).

        Returns:
            The deflection as a ``pin.Motion`` (linear [m], angular [rad]).

        Raises:
            AnalysisError: the wrench works on a zero-stiffness motion.
        """
        d = self.deflection(np.asarray(force.vector, dtype=float))
        return pin.Motion(d[:3].copy(), d[3:].copy())
