"""Assembly branches: a pose far from the actuators' zero is checked against a path from it.

A closed loop can close in more than one way (a five-bar's tip above or below its elbows,
a Delta's elbows in or out). The damped Newton of :mod:`pinflex.robot.pose` solves every
pose from one configuration, and far from it can land on another branch than the one the
model is drawn in: with its motors turned by up to 0.8 rad, the bundled five-bar closed
with its tip below the elbows at 9 of 289 poses of a grid, the 3T1R elsewhere at 2 of 40
random poses within 0.5 rad. The five-bar's first frequency was then 36-37 % off that of
the drawn branch (OpenSees' model of it, built from the closed form), another mode up to
66 %; the 3T1R's 22-25 % (2026-12-25).

That configuration is the actuators' zero with the loops closed (:func:`start`), not the
URDF zero: a model may be drawn with its loops open, and from there even poses near it
closed on another branch (the Gepetto 5-bar at 5 of 40 random poses within 0.25 rad of
its motors, the first 4 frequencies up to 102 % off; the Delta at 1, 9 %; now none). On
a model drawn closed (the bundled ones) the two are the same, bit for bit.

So a pose more than one :data:`STEP` from the actuators' zero (in any actuator) is
solved again along the straight path of its actuators, in steps of at most :data:`STEP`,
each closed from the last. Where the two configurations' joints lie more than
:data:`APART` (times the robot's size) apart, the path is walked again in half the steps,
until two walks agree (at most :data:`REFINE` times), and the pose's configuration is
theirs (said at INFO level). Where no two walks agree, the path passes where branches
meet (a singular configuration): the finest walk's is taken, and a warning says so. A
pose the path does not reach (it leaves the workspace on the way) keeps its direct
configuration, unchecked, said at INFO level. The rest keep their direct configuration
bit for bit.

Targets (a frame's placement, :class:`~pinflex.robot.pose.Target`): their Newton moves the
actuators too. They are checked the same way, along the straight path of their values
from where the actuators' zero puts the frame (each angle the short way round), in steps
of at most :data:`STEP` [rad] or that times the robot's size [m]. Measured on 40 random
targets each (where motors within 0.8, 0.5 and 0.3 rad put the frame), against their path
walked in 1024 steps where one in 256 ends within 1 % of it: solved from the URDF zero,
the Gepetto Delta's effector (y, z) was off at 28 of 31 (its first 4 frequencies up to
94 % off; even where the actuators' zero puts it, 18 %), the 3T1R's platform (x, y, z,
yaw) at 15 of 37 (up to 216 %); now at none and 1. The five-bar's tool (x, y) and the
2-PRRR's platform: none before or after. The cost, on the 3T1R's targets: 9.5 against
1.0 ms a target (the five-bar's 0.56 against 0.25, the 2-PRRR's 0.23 against 0.16).

Free motions. Where the loops leave free motions with the actuators held, two
configurations are compared on the joints those motions move at neither: a path drifts
along them (the 2-PRRR's arms swing, its joints drift 2-5 mm over 0.3 m of its sliders,
its frequencies up to 0.2 %), so the two can differ there on one branch. The 2-PRRR is
thus compared on its sliders and hips (which its actuators alone place: its direct
configuration is kept); the Gepetto Delta's and 5-bar's free motions spin their joint
spheres and move no joint: all their joints are compared.

Measured (2026-12-25), against the path walked in 1024 steps from the actuators' zero
where one in 256 steps ends within 1 % of it (a clear reference), joints more than 1 %
of the robot's size off counted:

- Gepetto Delta, 40 random poses within 0.8 rad (36 with a clear reference): 21 direct
  solves from the URDF zero off (the first 4 frequencies up to 51 %), 3 after the check;
  a 5 x 5 grid within 0.6 rad (22 clear): 9 off, 2 after.
- Gepetto 5-bar, 40 random poses within 0.8 rad (all clear): 7 off (up to 98 %), 2 after;
  the 5 x 5 grid: 2 off (36 %), 2 after.
- The bundled five-bar within 0.8 rad and 3T1R within 0.5 rad (40 random poses each, 40
  and 33 clear): 1 off each (37 and 46 %), none after; the 2-PRRR within 0.3 m: none.

What is left: a walk that agrees with the direct solve is not walked again, and both can
be off. At the Gepetto 5-bar's four poses left, walks in 1-3 steps end there (the grid's
two), and in up to 8 and 15 (the random two); a finer :data:`STEP` costs every pose
beyond it a walk (below). Where walks in 256 and 1024 steps part (the Delta's 4 of 40),
no path tells which branch the model is drawn in.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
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
prismatic one. At 0.1 fewer walks end on another branch than the fine paths while
agreeing with the direct solve (so unchecked): of 40 random poses within 0.8 rad, the
Gepetto Delta's 1 against 3, the Gepetto 5-bar's 2 against 2; but every pose beyond 0.1
rad walks a path: the five-bar map's poses within 0.15 rad closed in 0.196 against 0.090
ms a pose (2026-12-25)."""


APART = 0.01
"""Joints farther apart than this times the robot's size: another branch."""


def steps(robot: Robot, values: Mapping[str, float], scale: float) -> int:
    """Steps of the path from the actuators' zero to these values (1: none needed)."""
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


Way = tuple[int, Callable[[int, int], Any]]
"""A pose's path: its steps (1: none needed), and step ``k`` of ``n`` as a pose to solve
(actuator values, or a target; step ``n`` the pose itself)."""


def actuator_way(robot: Robot, values: Mapping[str, float], scale: float) -> Way:
    """The straight path of these actuator values from their zero."""
    def at(k: int, n: int) -> dict[str, float]:
        # the last step is the pose's own values, not their k / n multiples (rounding)
        return {j: v if k == n else v * k / n for j, v in values.items()}

    return steps(robot, values, scale), at


def on_the_path(robot: Robot, out: list[Any], ways: Mapping[int, Way], scale: float,
                solve: Callable[[Robot, list[Any], list[FloatArray | None]], list[Any]],
                compared: Callable[[FloatArray, FloatArray], NDArray[np.bool_]]) -> None:
    """Check the far poses of ``out`` against paths from the actuators' zero, in place.

    Args:
        robot: the robot.
        out: solved poses (:class:`~pinflex.robot.pose.Pose`, or the error a pose raised);
            an entry on another branch than its path's is replaced by the path's.
        ways: the entries to check (poses solved from :func:`start`) and their paths.
        scale: the robot's size [m].
        solve: the poses' solver without this check (poses, a start for each: None,
            the URDF zero), as :func:`~pinflex.robot.pose.solve_poses` without it.
        compared: (n_joints,) the joints two configurations are compared on: those the
            robot's free motions (its loops', its actuators held) move at neither, along
            which a path drifts (asked only where the two differ).
    """
    far = {i: n for i, (n, _) in ways.items() if n > 1}
    path = _walk(robot, out, ways, far, solve)
    # where a path leads elsewhere, it is walked again in half the steps until two agree
    pending = {i: far[i] for i, p in path.items() if not _decide(robot, out, i, p, scale,
                                                                  compared, taken=False)}
    for _ in range(REFINE):
        if not pending:
            break
        twice = {i: 2 * n for i, n in pending.items()}
        finer = _walk(robot, out, ways, twice, solve)
        for i in list(pending):
            if i not in finer:  # (said by _walk; the direct configuration kept)
                del pending[i]
            elif _apart(robot, path[i].q, finer[i].q, compared, scale)[1] <= APART * scale:
                del pending[i]
                _decide(robot, out, i, finer[i], scale, compared)
            else:
                path[i], pending[i] = finer[i], twice[i]
    for i, n in pending.items():
        log.warning("pose %s: paths from the actuators' zero in %d and %d steps "
                    "end on different assembly branches (joints up to %.3g m apart): the path "
                    "passes where branches meet (a singular configuration), and the branch "
                    "depends on how the robot got there; the finest path's is taken",
                    out[i].label, n // 2, n, _apart(robot, out[i].q, path[i].q, compared, scale)[1])
        out[i] = replace(path[i], name=out[i].name)


REFINE = 4
"""Times a path that leads elsewhere than the direct solve is walked again, in half the
steps each time, until two walks agree (the finest in :data:`STEP` / 16)."""


def _walk(robot: Robot, out: list[Any], ways: Mapping[int, Way], far: Mapping[int, int],
          solve: Callable[[Robot, list[Any], list[FloatArray | None]], list[Any]]
          ) -> dict[int, Any]:
    """The poses ``far`` (entry of ``out``: steps) solved along their ``ways``, together.

    Each step is closed from the last, the first from :func:`start`. A pose the path does
    not reach is left out (said at INFO level).
    """
    if not far:
        return {}
    q: dict[int, FloatArray | None] = dict.fromkeys(far, start(robot, solve))
    path: dict[int, Any] = {}
    for k in range(1, max(far.values(), default=0) + 1):
        at = [i for i in q if far[i] >= k]
        asked = [ways[i][1](k, far[i]) for i in at]
        for i, got in zip(at, solve(robot, asked, [q[i] for i in at]), strict=True):
            if isinstance(got, Exception):
                del q[i]
                path.pop(i, None)
                log.info("pose %s: not reached along its straight path from the actuators' "
                         "zero in %d steps (%s): its assembly branch is not checked",
                         out[i].label, far[i], got)
            else:
                q[i] = got.q
                path[i] = got
    return path


def start(robot: Robot,
          solve: Callable[[Robot, list[Any], list[FloatArray | None]], list[Any]]
          ) -> FloatArray | None:
    """Where every path starts: the actuators at zero, the loops closed from the URDF zero.

    Found once; None (the URDF zero itself) where the loops do not close there.

    Not the URDF zero: a model may be drawn with its loops open (the Gepetto 5-bar's
    closure 1.6 rad and 0.15 m from closed), and a first step closed from there can land
    on either branch, as a direct solve does: the 5-bar's paths from there to its motors
    at (0.27, 0.24) rad in 4, 6 or 8 steps ended with its tip 0.87 m from those in 1-3 or
    16-256 steps, and at (0.5, 0.66) and (-0.75, -0.6) on the other side of its direct
    solves, which were right (tests/test_newton.py).
    """
    key = "branch start"
    if key not in robot.cache:
        got = solve(robot, [{}], [None])[0]  # (every actuator at its zero)
        robot.cache[key] = None if isinstance(got, Exception) else got.q
    return cast("FloatArray | None", robot.cache[key])


def _apart(robot: Robot, qa: FloatArray, qb: FloatArray,
           compared: Callable[[FloatArray, FloatArray], NDArray[np.bool_]], scale: float
           ) -> tuple[float, float]:
    """How far apart two configurations' joints lie [m]: all of them, and those compared.

    The joints compared are asked for only where the first is above :data:`APART`.
    """
    d = np.linalg.norm(joint_origins(robot, qa) - joint_origins(robot, qb), axis=1)
    if float(d.max()) <= APART * scale:
        return float(d.max()), float(d.max())
    return float(d.max()), float(d[compared(qa, qb)].max(initial=0.0))


def _decide(robot: Robot, out: list[Any], i: int, path: Any, scale: float,
            compared: Callable[[FloatArray, FloatArray], NDArray[np.bool_]],
            taken: bool = True) -> bool:
    """Pose ``i``'s configuration against its path's: whether it is settled.

    Kept where the two lie within :data:`APART`, or apart only in joints free motions
    move (said); else, with ``taken``, the path's (said; two walks agreed on it),
    without, left for a finer walk (False).
    """
    d = _apart(robot, out[i].q, path.q, compared, scale)
    if d[0] <= APART * scale:
        return True
    if d[1] <= APART * scale:
        log.info("pose %s: the loop closed %.3g m away (a joint) from where the path from "
                 "the actuators' zero leads, all of it in joints the robot's free "
                 "motions move (along which a path drifts): the direct configuration is "
                 "kept, and may be on another assembly branch", out[i].label, d[0])
        return True
    if not taken:
        return False
    log.info("pose %s: the loop closed on another assembly branch than the path from the "
             "actuators' zero leads to (joints up to %.3g m apart): the path's "
             "configuration is taken", out[i].label, d[1])
    out[i] = replace(path, name=out[i].name)
    return True
