"""URDF joint limits at a configuration: which joints a pose puts outside them.

The limits are the URDF's ``<limit lower upper>`` of revolute and prismatic joints, as read
by :mod:`pinflex.io.urdf`. A pose outside them is analysed (the mechanism is what it is)
but said: a warning per joint, naming the value and the limits. A passive revolute
joint's angle, found by loop closure, counts modulo whole turns; an actuated one as given.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)


def outside_limits(robot: Robot, q: FloatArray, tol: float = 1e-9) -> list[str]:
    """One line per revolute or prismatic joint that ``q`` puts outside its URDF limits.

    Args:
        robot: the robot.
        q: (nq,) Pinocchio configuration.
        tol: allowance beyond a limit [m or rad].
    """
    out = []
    for jn, ji in robot.urdf.joints.items():
        if (ji.type not in ("revolute", "prismatic") or jn in robot.closures.replace
                or not robot.model.existJointName(jn)):
            continue
        j = robot.model.joints[robot.model.getJointId(jn)]
        if j.nq != 1:
            continue
        v = float(q[j.idx_q])
        lo = -np.inf if ji.lower is None else ji.lower
        hi = np.inf if ji.upper is None else ji.upper
        if lo == hi == 0.0:
            continue  # urdfdom's default when a limit is not given
        if ji.type == "revolute" and jn not in robot.actuated and np.isfinite(lo):
            # a passive angle found by loop closure may be wound by whole turns
            v = lo + float(np.mod(v - lo + tol, 2.0 * np.pi)) - tol
        if v < lo - tol or v > hi + tol:
            unit = "rad" if ji.type == "revolute" else "m"
            out.append(f"{robot.urdf.path.name}: joint {jn!r} at {v:.6g} {unit} is outside its "
                       f"limits [{lo:.6g}, {hi:.6g}]")
    return out


def warn_outside_limits(robot: Robot, q: FloatArray, pose: str) -> None:
    """Log a warning per joint that the pose puts outside its URDF limits."""
    for msg in outside_limits(robot, q):
        log.warning("pose %r: %s", pose, msg)
