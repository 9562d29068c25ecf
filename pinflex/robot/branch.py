"""Assembly branches: a pose far from the URDF zero is checked against a path from it.

A closed loop can close in more than one way (a five-bar's tip above or below its elbows,
a Delta's elbows in or out). The damped Newton of :mod:`pinflex.robot.pose` starts every
pose from the URDF zero configuration, and far from it can land on another branch than
the one the model is drawn in: with its motors turned by up to 0.8 rad, the bundled
five-bar closed with its tip below the elbows at 9 of 289 poses of a grid, the 3T1R
elsewhere at 2 of 40 random poses within 0.5 rad. The five-bar's first frequency was then
36-37 % off that of the drawn branch (OpenSees' model of it, built from the closed form),
another mode up to 66 %; the 3T1R's 22-25 % (2026-12-25).

So a pose more than one :data:`STEP` from the URDF zero (in any actuator) is solved
again along the straight path of its actuators from there, in steps of at most
:data:`STEP`, each closed from the last; where the two configurations' joints lie more
than :data:`APART` (times the robot's size) apart, the pose's is the path's, and the
log says so. Not on a robot whose loops leave it free motions with its actuators held
(the 2-PRRR, the Gepetto Delta and 5-bar): a path drifts along them (the 2-PRRR's
joints by 2-5 mm over 0.3 m of its sliders, its frequencies by up to 0.2 %), so that the
two configurations differ without being on two branches; there the direct configuration
is kept and the difference said at INFO level. Measured on the bundled five-bar: the
path in steps of 0.5 rad or less ends on the drawn branch at every pose of that grid
(the same joints within 2e-12 m as in steps of 0.025 rad). A pose the path does not
reach (it leaves the workspace on the way) keeps its direct configuration, unchecked,
said at INFO level. The rest keep their direct configuration bit for bit.

Left open: the models with free motions. The Gepetto Delta and 5-bar end their direct
solves 1 cm or more away from a path in steps of 0.025 rad at 26 and 11 of 40 poses
within 0.8 rad (a path in steps of 0.2 rad at 9 and 5): some of it drift, some of it other
branches, which this check does not tell apart.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.robot.kinematics import scratch_data
from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

STEP = 0.25
"""Largest step of the path [rad] for a revolute actuator; times the robot's size [m] for a
prismatic one."""

APART = 0.01
"""Joints farther apart than this times the robot's size: another branch."""


def steps(robot: Robot, values: Mapping[str, float], scale: float) -> int:
    """Steps of the path from the URDF zero to these actuator values (1: none needed)."""
    sizes = cast("dict[str, float] | None", robot.cache.get(("branch steps", scale)))
    if sizes is None:  # found once: the poses of a map ask for each actuator
        sizes = {}
        for joint in robot.actuated:
            short = robot.model.joints[robot.joint_id(joint)].shortname()
            prismatic = short.removeprefix("JointModel").startswith("P")
            sizes[joint] = STEP * (scale if prismatic else 1.0)
        robot.cache[("branch steps", scale)] = sizes
    return max([1, *(math.ceil(abs(v) / sizes[j]) for j, v in values.items())])


def joint_origins(robot: Robot, q: FloatArray) -> FloatArray:
    """(n_joints, 3) every joint's origin at configuration ``q`` [m]."""
    data = scratch_data(robot)
    pin.forwardKinematics(robot.model, data, q)
    return np.array([M.translation for M in data.oMi])


def on_the_path(robot: Robot, out: list[Any], which: Sequence[int], scale: float,
                solve: Callable[[Robot, list[Any], list[FloatArray | None]], list[Any]],
                free_motions: Callable[[], bool]) -> None:
    """Check the far poses of ``out`` against paths from the URDF zero, in place.

    Args:
        robot: the robot.
        out: solved poses (:class:`~pinflex.robot.pose.Pose`, or the error a pose raised);
            an entry on another branch than its path's is replaced by the path's.
        which: the entries to check: Poses of actuator values solved from the URDF zero.
        scale: the robot's size [m].
        solve: the poses' solver without this check (poses, a start for each: None,
            the URDF zero), as :func:`~pinflex.robot.pose.solve_poses`.
        free_motions: whether the robot's loops leave it free motions, its actuators
            held (asked only where two configurations differ): a path drifts along them,
            so the direct configuration is kept (and the difference said).
    """
    far = {i: n for i in which if (n := steps(robot, out[i].actuated, scale)) > 1}
    q: dict[int, FloatArray | None] = dict.fromkeys(far)
    path: dict[int, Any] = {}
    for k in range(1, max(far.values(), default=0) + 1):
        at = [i for i in q if far[i] >= k]
        # the last step is the pose's own values, not their k / n multiples (rounding)
        asked = [{j: v if k == far[i] else v * k / far[i] for j, v in out[i].actuated.items()}
                 for i in at]
        for i, got in zip(at, solve(robot, asked, [q[i] for i in at]), strict=True):
            if isinstance(got, Exception):
                del q[i]
                log.info("pose %s: not reached along the straight path of its actuators from "
                         "the URDF zero (%s): its assembly branch is not checked",
                         out[i].name, got)
            else:
                q[i] = got.q
                path[i] = got
    for i in q:
        apart = float(np.max(np.linalg.norm(joint_origins(robot, out[i].q)
                                            - joint_origins(robot, path[i].q), axis=1)))
        if apart <= APART * scale:
            continue
        if free_motions():
            log.info("pose %s: the loop closed %.3g m away (a joint) from where the path from "
                     "the URDF zero leads; the robot has free motions, along which a path "
                     "drifts: the direct configuration is kept, and may be on another "
                     "assembly branch", out[i].name, apart)
            continue
        log.info("pose %s: the loop closed on another assembly branch than the path from "
                 "the URDF zero leads to (joints up to %.3g m apart): the path's "
                 "configuration is taken", out[i].name, apart)
        out[i] = replace(path[i], name=out[i].name)
