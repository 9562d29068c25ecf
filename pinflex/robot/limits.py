"""URDF joint limits at a configuration: which joints a pose puts outside them.

The limits are the URDF's ``<limit lower upper>`` of revolute and prismatic joints, as read
by :mod:`pinflex.io.urdf`. A pose outside them is analysed (the mechanism is what it is)
but said: a warning per joint, naming the value and the limits. A passive revolute
joint's angle, found by loop closure, counts modulo whole turns; an actuated one as given.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)


@dataclass(frozen=True)
class _Limits:
    """The limited joints of a robot as arrays (found once, kept in ``robot.cache``)."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    idx_q: NDArray[np.intp]
    lower: FloatArray
    upper: FloatArray
    wound: NDArray[np.bool_]  # passive revolute with a finite lower limit: modulo turns
    base: FloatArray  # the lower limit where wound, else 0 (finite)


def _limits(robot: Robot) -> _Limits:
    found = cast("_Limits | None", robot.cache.get("joint limits"))
    if found is not None:
        return found
    rows = []
    for jn, ji in robot.urdf.joints.items():
        if (ji.type not in ("revolute", "prismatic") or jn in robot.closures.replace
                or not robot.model.existJointName(jn)):
            continue
        j = robot.model.joints[robot.model.getJointId(jn)]
        if j.nq != 1:
            continue
        lo = -np.inf if ji.lower is None else ji.lower
        hi = np.inf if ji.upper is None else ji.upper
        if lo == hi == 0.0:
            continue  # urdfdom's default when a limit is not given
        wound = ji.type == "revolute" and jn not in robot.actuated and bool(np.isfinite(lo))
        rows.append((jn, "rad" if ji.type == "revolute" else "m", int(j.idx_q), float(lo),
                     float(hi), wound))
    out = _Limits(tuple(r[0] for r in rows), tuple(r[1] for r in rows),
                  np.array([r[2] for r in rows], dtype=np.intp),
                  np.array([r[3] for r in rows], dtype=float),
                  np.array([r[4] for r in rows], dtype=float),
                  np.array([r[5] for r in rows], dtype=bool),
                  np.array([r[3] if r[5] else 0.0 for r in rows], dtype=float))
    robot.cache["joint limits"] = out
    return out


def outside_limits(robot: Robot, q: FloatArray, tol: float = 1e-9) -> list[str]:
    """One line per revolute or prismatic joint that ``q`` puts outside its URDF limits.

    Args:
        robot: the robot.
        q: (nq,) Pinocchio configuration.
        tol: allowance beyond a limit [m or rad].
    """
    lim = _limits(robot)
    v = np.asarray(q, dtype=float)[lim.idx_q]
    # a passive angle found by loop closure may be wound by whole turns
    lo = lim.base
    v = np.where(lim.wound, lo + np.mod(v - lo + tol, 2.0 * np.pi) - tol, v)
    out = []
    for i in np.flatnonzero((v < lim.lower - tol) | (v > lim.upper + tol)):
        out.append(f"{robot.urdf.path.name}: joint {lim.names[i]!r} at {v[i]:.6g} "
                   f"{lim.units[i]} is outside its limits [{lim.lower[i]:.6g}, "
                   f"{lim.upper[i]:.6g}]")
    return out


def warn_outside_limits(robot: Robot, q: FloatArray, pose: str) -> None:
    """Log a warning per joint that the pose puts outside its URDF limits.

    ``pose``: the pose as messages name it (``Pose.label``).
    """
    for msg in outside_limits(robot, q):
        log.warning("pose %s: %s", pose, msg)
