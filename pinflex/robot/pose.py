"""Poses: actuated joints set, passive joints found by closing the loops.

Pinocchio 4.1 has no closure solver, and models are often drawn open at q = 0, so every
pose is found by a damped Newton (Levenberg-Marquardt) iteration on the closure
residuals with the actuated joints held, using Pinocchio's frame Jacobians
(:mod:`pinflex.robot.newton`; a map's poses are solved together, :func:`solve_poses`,
each as if alone). The remaining gap is checked; a closure that cannot be closed is an
error naming the pair.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.rank import rank
from pinflex.errors import ClosureError, ConfigError
from pinflex.io.package import MAX_POSE
from pinflex.robot.branch import STEP, Way, actuator_way, on_the_path, start
from pinflex.robot.closure import closure_gaps, loops
from pinflex.robot.kinematics import neutral_data, scratch_data
from pinflex.robot.limits import warn_outside_limits
from pinflex.robot.newton import Problem, newton_many
from pinflex.robot.robot import Robot

FloatArray = NDArray[np.float64]
log = logging.getLogger(__name__)

GAP_TOL = 1e-7  # [m] and [rad]


TARGET_KEYS = ("x", "y", "z", "roll", "pitch", "yaw")


@dataclass(frozen=True)
class Target:
    """A pose given by where a frame is.

    Any subset of its world x, y, z [m] and roll, pitch, yaw [rad] (URDF convention).
    All joints, actuators included, are then solved.

    Attributes:
        frame: Pinocchio frame name (a link, joint or fixed-joint frame).
        values: {key: value} with keys among x, y, z, roll, pitch, yaw.
    """

    frame: str
    values: Mapping[str, float]

    def __post_init__(self) -> None:
        bad = sorted(set(self.values) - set(TARGET_KEYS))
        if bad:
            raise ConfigError(
                f"target of frame {self.frame!r}: {bad[0]!r} is not one of {', '.join(TARGET_KEYS)}"
            )
        for k, v in self.values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) \
                    or not np.isfinite(v) or abs(v) > MAX_POSE:
                raise ConfigError(f"target of frame {self.frame!r}: {k} = {v!r} must be a "
                                  f"finite number [m or rad]")
        if not self.values:
            raise ConfigError(f"target of frame {self.frame!r}: give at least one of "
                              f"{', '.join(TARGET_KEYS)}")


@dataclass(frozen=True)
class Pose:
    """A solved pose.

    Attributes:
        name: pose name ("default" when none was given, "custom" for a dict).
        q: (nq,) Pinocchio configuration.
        actuated: actuated joint values [m or rad].
        gap: largest remaining closure gap [m] (a rotation gap times the robot's size).
    """

    name: str
    q: FloatArray
    actuated: dict[str, float]
    gap: float

    @property
    def label(self) -> str:
        """The pose as messages name it: its name, and a dict's actuator values.

        The poses of a map, given as dicts, are all named "custom".
        """
        if self.name != "custom":
            return repr(self.name)
        return f"'custom' ({', '.join(f'{j}={v:.6g}' for j, v in self.actuated.items())})"


def pose_values(robot: Robot, pose: str | Mapping[str, float] | Target | None
                ) -> tuple[str, dict[str, float]]:
    """Resolve a pose argument to (name, actuated joint values).

    Raises:
        ConfigError: unknown pose name or joint.
    """
    fx = robot.flex
    if pose is None:
        if fx.pose is not None:
            return fx.pose, dict(fx.poses[fx.pose])
        return "default", {}
    if isinstance(pose, Target):
        return "target", {}
    if isinstance(pose, str):
        if pose not in fx.poses:
            raise ConfigError(
                f"pose {pose!r} is not in {fx.source} [poses] "
                f"(defined: {', '.join(fx.poses) or 'none'})"
            )
        return pose, dict(fx.poses[pose])
    vals = {}
    actuated = robot.actuated
    for k, v in pose.items():
        if k not in actuated:
            raise ConfigError(
                f"pose: {k!r} is not an actuated joint (name_mot: {', '.join(actuated)})"
            )
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ConfigError(f"pose: {k} = {v!r} is not a number [m or rad]")
        if not np.isfinite(v) or abs(v) > MAX_POSE:
            raise ConfigError(f"pose: {k} = {v!r} must be a finite number of at most "
                              f"{MAX_POSE:g} in size [m or rad]")
        vals[k] = float(v)
    return "custom", vals


def _actuators(robot: Robot) -> list[tuple[str, int, int, int, int, int]]:
    """(name, joint id, idx_q, nq, idx_v, nv) per actuated joint (found once)."""
    found = cast("list[tuple[str, int, int, int, int, int]] | None",
                 robot.cache.get("actuator slots"))
    if found is None:
        found = []
        for jn in robot.actuated:
            jid = robot.joint_id(jn)
            j = robot.model.joints[jid]
            found.append((jn, jid, int(j.idx_q), int(j.nq), int(j.idx_v), int(j.nv)))
        robot.cache["actuator slots"] = found
    return found


def _set_joint(model: pin.Model, q: FloatArray, jid: int, idx_q: int, nq: int, nv: int,
               value: float) -> None:
    if nq == 1:
        q[idx_q] = value
    elif nq == 2 and nv == 1:  # continuous joint: (cos, sin)
        q[idx_q] = np.cos(value)
        q[idx_q + 1] = np.sin(value)
    else:
        raise ConfigError(
            f"joint {model.names[jid]!r} has {nq} coordinates: cannot set one value"
        )


def residual(robot: Robot, data: pin.Data, q: FloatArray, with_jac: bool = True,
             target: Target | None = None,
             ) -> tuple[FloatArray, FloatArray | None, list[tuple[str, float, float]]]:
    """Closure residual (translations [m] then rotations [rad]), its Jacobian and gaps.

    The closures' rows (:mod:`pinflex.robot.closure`), then one row per component of
    ``target``.

    Returns:
        residual (m,), Jacobian (m, nv) or None, and per closure (name, position gap [m],
        rotation gap [rad]).
    """
    Q = np.asarray(q, dtype=float)[None]
    targets = None if target is None else [target]
    r = _residuals(robot, data, Q, targets)[0]
    J = _jacobians(robot, data, Q, targets)[0] if with_jac else None
    return r, J, _gaps(robot, r, target)


def _residuals(robot: Robot, data: pin.Data, Q: FloatArray,
               targets: Sequence[Target] | None) -> FloatArray:
    """(k, m) the residual at each configuration of ``Q`` (k, nq).

    ``targets[i]`` is configuration i's target (the same frame and keys for all), or None.
    """
    model = robot.model
    lp = loops(robot)
    if targets is None:
        return lp.residuals(model, data, Q)
    fid = robot.frame_id(targets[0].frame, "target")
    rows = []
    for i, target in enumerate(targets):
        rows.append(lp.residuals(model, data, Q[i : i + 1])[0])  # data: Q[i]'s kinematics
        M = pin.updateFramePlacement(model, data, fid)
        rpy = pin.rpy.matrixToRpy(M.rotation)
        e = [M.translation[k] - float(target.values[key]) if k < 3
             else float(np.angle(np.exp(1j * (rpy[k - 3] - float(target.values[key])))))
             for k, key in enumerate(TARGET_KEYS) if key in target.values]
        rows.append(np.array(e))
    return np.concatenate(rows).reshape(len(Q), -1)


def _jacobians(robot: Robot, data: pin.Data, Q: FloatArray,
               targets: Sequence[Target] | None, columns: NDArray[np.intp] | None = None
               ) -> FloatArray:
    """(k, m, nv) the Jacobian of :func:`_residuals` at each configuration of ``Q``.

    Only the velocities ``columns`` (k, m, columns.size) if given.
    """
    model = robot.model
    lp = loops(robot)
    if targets is None:
        return lp.jacobians(model, data, Q, columns)
    target = targets[0]  # the rows depend on its frame and keys only
    cols = slice(None) if columns is None else columns
    fid = robot.frame_id(target.frame, "target")
    out = []
    for i in range(len(Q)):
        Jc = lp.jacobians(model, data, Q[i : i + 1], columns)[0]  # data: Q[i]'s Jacobians
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, cols]
        rpy = pin.rpy.matrixToRpy(pin.updateFramePlacement(model, data, fid).rotation)
        Einv = np.linalg.pinv(pin.rpy.computeRpyJacobian(rpy, pin.LOCAL_WORLD_ALIGNED))
        out.append(np.vstack([Jc, *[J[k] if k < 3 else Einv[k - 3] @ J[3:]
                                    for k, key in enumerate(TARGET_KEYS)
                                    if key in target.values]]))
    return np.array(out)


def _gaps(robot: Robot, r: FloatArray, target: Target | None
          ) -> list[tuple[str, float, float]]:
    """Per closure and target component: (name, gap [m], gap [rad]) of a residual."""
    m = loops(robot).rows.size
    gaps = closure_gaps(robot, r[:m])
    if target is not None:
        keys = [(k, key) for k, key in enumerate(TARGET_KEYS) if key in target.values]
        for (k, key), e in zip(keys, r[m:], strict=True):
            gaps.append((f"target {target.frame}.{key}", abs(e) if k < 3 else 0.0,
                         abs(e) if k >= 3 else 0.0))
    return gaps


def solve_pose(
    robot: Robot,
    pose: str | Mapping[str, float] | Target | None = None,
    q0: FloatArray | None = None,
    max_iter: int = 200,
) -> Pose:
    """Find the configuration of a pose: actuated joints set, loops closed.

    Args:
        robot: the robot.
        pose: a pose name from flex.toml, a dict {actuated joint: value [m or rad]}, a
            :class:`Target` (a frame's placement; actuators are then solved too), or None
            for flex.toml's default pose (else actuated joints at 0).
        q0: starting configuration (default: the actuators' zero with the loops closed
            from the URDF zero; the URDF zero for a robot without loops). Given, the pose
            is not checked against a path (:mod:`pinflex.robot.branch`).
        max_iter: Newton iterations.

    Raises:
        ConfigError: an unknown pose name or joint, or a value that is not a number.
        ClosureError: a loop does not close, or a target cannot be reached; names the
            pair (or target component) and the remaining gap.
    """
    got = solve_poses(robot, [pose], [q0], max_iter)[0]
    if isinstance(got, Exception):
        raise got
    return got


def solve_poses(
    robot: Robot,
    poses: Sequence[str | Mapping[str, float] | Target | None],
    q0: Sequence[FloatArray | None] | None = None,
    max_iter: int = 200,
) -> list[Pose | ConfigError | ClosureError | np.linalg.LinAlgError]:
    """:func:`solve_pose` of each pose, their loops closed together.

    The poses' Newton iterations share their arithmetic (:mod:`pinflex.robot.newton`):
    each pose's configuration is the one :func:`solve_pose` finds for it alone, bit for
    bit, whatever the other poses are.

    Args:
        robot: the robot.
        poses: as :func:`solve_pose`'s ``pose``, one per pose.
        q0: a starting configuration per pose (None: as :func:`solve_pose`'s default).
        max_iter: Newton iterations.

    Returns:
        Per pose, in order, its :class:`Pose` or the error :func:`solve_pose` would
        raise for it.
    """
    def along(robot: Robot, asked: list[Mapping[str, float] | Target],
              starts: list[FloatArray | None]) -> list[object]:
        return list(_solved(robot, asked, starts, max_iter))  # not checked again

    starts = list(q0) if q0 is not None else [None] * len(poses)
    if robot.closures.pairs and any(q is None for q in starts):
        # from the actuators' zero closed, not the URDF zero: a model drawn with its loops
        # open closed from there on another branch (pinflex.robot.branch.start)
        home = start(robot, along)
        starts = [home if q is None else q for q in starts]
    out = _solved(robot, poses, starts, max_iter)
    # far from the actuators' zero, the branch a path from it leads to (pinflex.robot.branch)
    which = [i for i, got in enumerate(out) if isinstance(got, Pose)
             and (q0 is None or q0[i] is None)]
    if which and robot.closures.pairs:  # (a robot without loops has one configuration)
        scale = _scale(robot)
        ways = {}
        for i in which:
            pose = poses[i]
            ways[i] = _target_way(robot, pose, scale, along) if isinstance(pose, Target) \
                else actuator_way(robot, cast("Pose", out[i]).actuated, scale)
        on_the_path(robot, out, ways, scale, along,
                    lambda a, b: _compared_joints(robot, (a, b)))
    for got in out:  # the configurations returned, not those the path passed through
        if isinstance(got, Pose):
            warn_outside_limits(robot, got.q, got.label)
    return out


def _target_way(robot: Robot, target: Target, scale: float,
                solve: Callable[[Robot, list[Any], list[FloatArray | None]], list[Any]]
                ) -> Way:
    """The straight path of a target from where the actuators' zero puts its frame.

    Its values go from the frame's there (the start of every path,
    :func:`pinflex.robot.branch.start`) to the target's, each angle the short way round,
    in steps of at most :data:`~pinflex.robot.branch.STEP` [rad] or that times the robot's
    size [m]. One step (no check) where the loops do not close at the actuators' zero.
    """
    q = start(robot, solve)
    if q is None:
        return 1, lambda k, n: target
    data = scratch_data(robot)
    pin.forwardKinematics(robot.model, data, q)
    M = pin.updateFramePlacement(robot.model, data, robot.frame_id(target.frame, "target"))
    rpy = pin.rpy.matrixToRpy(M.rotation)
    begin, delta = {}, {}
    for k, key in enumerate(TARGET_KEYS):
        if key in target.values:
            begin[key] = float(M.translation[k] if k < 3 else rpy[k - 3])
            d = float(target.values[key]) - begin[key]
            delta[key] = d if k < 3 else float(np.angle(np.exp(1j * d)))
    n = max([1, *(math.ceil(abs(d) / (STEP * (scale if key in ("x", "y", "z") else 1.0)))
                  for key, d in delta.items())])

    def at(k: int, n: int) -> Target:
        if k == n:
            return target
        return Target(target.frame, {key: begin[key] + delta[key] * k / n for key in delta})

    return n, at


def _solved(robot: Robot, poses: Sequence[str | Mapping[str, float] | Target | None],
            q0: Sequence[FloatArray | None] | None, max_iter: int
            ) -> list[Pose | ConfigError | ClosureError | np.linalg.LinAlgError]:
    """:func:`solve_poses` without the branch check and the joint limits."""
    if q0 is not None and len(q0) != len(poses):
        raise ConfigError(f"q0: {len(q0)} starting configurations for {len(poses)} poses "
                          f"(give one per pose, or None)")
    out: list[Pose | ConfigError | ClosureError | np.linalg.LinAlgError | None] = \
        [None] * len(poses)
    Kind = tuple[str, tuple[str, ...]] | None  # the target's frame and keys, or none
    groups: dict[Kind, list[tuple[int, str, dict[str, float], FloatArray, Target | None]]] = {}
    held_of: dict[Kind, NDArray[np.bool_]] = {}
    for i, pose in enumerate(poses):
        try:
            name, vals, q, held, target = _start(robot, pose,
                                                 None if q0 is None else q0[i])
        except ConfigError as exc:
            out[i] = exc
            continue
        kind = None if target is None else (
            target.frame, tuple(k for k in TARGET_KEYS if k in target.values))
        groups.setdefault(kind, []).append((i, name, vals, q, target))
        held_of[kind] = held
    data = scratch_data(robot)
    scale = _scale(robot)
    for kind, members in groups.items():
        targets = None if kind is None else [cast("Target", m[4]) for m in members]
        Q, R, failed = newton_many(
            _problem(robot, data, scale, targets, held_of[kind], max_iter),
            np.array([m[3] for m in members]))
        for row, (i, name, vals, _, target) in enumerate(members):
            singular = failed[row]
            if singular is not None:
                out[i] = singular
                continue
            try:
                out[i] = _finish(robot, name, vals, Q[row].copy(), R[row], target, scale)
            except ClosureError as err:
                out[i] = err
    return cast("list[Pose | ConfigError | ClosureError | np.linalg.LinAlgError]", out)


def _start(robot: Robot, pose: str | Mapping[str, float] | Target | None,
           q0: FloatArray | None
           ) -> tuple[str, dict[str, float], FloatArray, NDArray[np.bool_], Target | None]:
    """A pose's name, actuated values, starting configuration, held velocities, target."""
    model = robot.model
    name, vals = pose_values(robot, pose)
    q = pin.neutral(model) if q0 is None else np.array(q0, dtype=float)
    target = pose if isinstance(pose, Target) else None
    if target is not None:
        robot.frame_id(target.frame, "target")
    held = np.zeros(model.nv, dtype=bool)
    neutral = pin.neutral(model)
    for jn, jid, iq, nq, iv, nv in ([] if target is not None else _actuators(robot)):
        # An actuator the pose does not name is at its default (0, the URDF zero), never
        # at whatever a warm start (q0) left it.
        if jn in vals or nq <= 2:
            _set_joint(model, q, jid, iq, nq, nv, vals.get(jn, 0.0))
            vals.setdefault(jn, 0.0)
        else:
            q[iq : iq + nq] = neutral[iq : iq + nq]
        held[iv : iv + nv] = True
    return name, vals, q, held, target


def _problem(robot: Robot, data: pin.Data, scale: float, targets: list[Target] | None,
             held: NDArray[np.bool_], max_iter: int) -> Problem:
    """The closure Newton of the poses of one kind.

    ``targets``: one per pose (the same frame and keys), or None (no target).
    """
    model = robot.model
    free = (~held).nonzero()[0]
    lp = loops(robot)

    def residuals(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        if targets is None:
            return lp.residuals(model, data, Q)
        return _residuals(robot, data, Q, [targets[i] for i in index])

    def jacobians(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        if targets is None:
            return lp.jacobians(model, data, Q, free)
        return _jacobians(robot, data, Q, [targets[i] for i in index], free)

    def step(Q: FloatArray, DV: FloatArray) -> FloatArray:
        dv = np.zeros((len(Q), model.nv))
        dv[:, free] = DV
        out = np.empty_like(Q)
        for i in range(len(Q)):  # by index: iterating an array ends in an IndexError
            out[i] = pin.integrate(model, Q[i], dv[i])
        return out

    # converged when every residual, rotations times the robot's size [m], is tiny
    return Problem(residuals, jacobians, step,
                   _weights(robot, scale, None if targets is None else targets[0]),
                   1e-12 * max(1.0, scale), max_iter)


def _finish(robot: Robot, name: str, vals: dict[str, float], q: FloatArray, r: FloatArray,
            target: Target | None, scale: float) -> Pose:
    """The pose of the Newton's last ``q`` and residual ``r``, its gaps checked."""
    model = robot.model
    gaps = _gaps(robot, r, target)
    # gaps compared in metres: a rotation gap [rad] times the robot's size [m]
    worst = max(gaps, key=lambda g: max(g[1], scale * g[2]), default=("", 0.0, 0.0))
    gap = max(worst[1], scale * worst[2])
    if gap > GAP_TOL * max(1.0, scale) and worst[0].startswith("target"):
        raise ClosureError(
            f"{worst[0]} cannot be reached: remaining error {worst[1]:.3g} m, {worst[2]:.3g} rad "
            f"(outside the workspace, or a singular pose)"
        )
    if gap > GAP_TOL * max(1.0, scale):
        raise ClosureError(
            f"{robot.closures.source}: closure {worst[0]} does not close at pose {name!r}: "
            f"remaining gap {worst[1]:.3g} m, {worst[2]:.3g} rad (unreachable pose, or the "
            f"model is drawn too far from closed)"
        )
    if target is not None:
        for jn in robot.actuated:
            j = model.joints[robot.joint_id(jn)]
            vals[jn] = (float(np.arctan2(q[j.idx_q + 1], q[j.idx_q])) if j.nq == 2
                        else float(q[j.idx_q]))
    return Pose(name, q, {k: float(v) for k, v in vals.items()}, gap)


def _weights(robot: Robot, scale: float, target: Target | None = None) -> FloatArray:
    w = []
    for _, _, kind in robot.closures.pairs:
        w += [1.0] * 3 if kind == "3d" else [1.0] * 3 + [scale] * 3
    if target is not None:
        w += [1.0 if k in ("x", "y", "z") else scale for k in TARGET_KEYS if k in target.values]
    return np.array(w)


MOVED = 1e-8
"""A joint's origin moves along a free motion where its speed exceeds this times the robot's
size per unit of the motion (rounding leaves 1e-17 to 1e-15 on the Gepetto Delta's joints,
which its sphere spins do not move; the 2-PRRR's knees and wrists 0.73 and 0.95 m, its
size 2.5 m)."""


def _compared_joints(robot: Robot, qs: Sequence[FloatArray]) -> NDArray[np.bool_]:
    """(n_joints,) the joints two assemblies are compared on (the universe included).

    Those whose origins no free motion of the loops (its actuators held: the null space of
    the closure Jacobian, its rotation rows times the robot's size as the Newton weighs
    them) moves at any of the configurations ``qs``. All of them on a robot without free
    motions (the five-bar, the 3T1R, the 6-UPS) or whose free motions spin its joint
    spheres (the Gepetto Delta and 5-bar); the 2-PRRR's swing its arms, and leave the
    sliders and hips. Asked at the configurations themselves, not at the URDF zero, where
    the loops may be open (the Gepetto 5-bar's there leave it two free motions, one
    moving its tip; closed, one that moves no joint).
    """
    model = robot.model
    keep = np.ones(model.njoints, dtype=bool)
    scale = _scale(robot)
    free = (~_held(robot)).nonzero()[0]
    data = scratch_data(robot)
    for q in qs:
        J = _weights(robot, scale)[:, None] * loops(robot).jacobians(model, data, q[None],
                                                                     free)[0]
        _, values, Vt = np.linalg.svd(J)
        N = Vt[rank(values, what="free motions of the loops"):].T  # (free, k), orthonormal
        if not N.shape[1]:
            continue
        # data holds the joint Jacobians at q (Loops.jacobians)
        for j in range(1, model.njoints):
            speed = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)[:3, free] @ N
            if float(np.abs(speed).max(initial=0.0)) > MOVED * scale:
                keep[j] = False
    return keep


def _held(robot: Robot) -> NDArray[np.bool_]:
    """(nv,) True at the actuators' velocities."""
    held = np.zeros(robot.model.nv, dtype=bool)
    for _, _, _, _, iv, nv in _actuators(robot):
        held[iv : iv + nv] = True
    return held


def _scale(robot: Robot) -> float:
    """The robot's size [m] (>= 1 mm): the extent of its frames at the URDF zero pose."""
    scale = cast("float | None", robot.cache.get("size"))
    if scale is None:
        pts = np.array([f.translation for f in neutral_data(robot).oMf])
        scale = max(float(np.linalg.norm(pts.max(0) - pts.min(0))), 1e-3)
        robot.cache["size"] = scale
    return scale


def pose_at(robot: Robot, q: FloatArray, name: str = "q") -> Pose:
    """The pose of a configuration the caller already has: loops checked, not solved.

    Args:
        robot: the robot.
        q: (nq,) Pinocchio configuration.
        name: the pose name the result reports.

    Raises:
        ConfigError: ``q`` is not an (nq,) vector of finite numbers.
        ClosureError: a loop is open at ``q``: names the closure and the gap [m, rad].
    """
    model = robot.model
    qa = np.asarray(q, dtype=float).reshape(-1) if np.ndim(q) else np.zeros(0)
    if qa.shape != (model.nq,) or not np.all(np.isfinite(qa)):
        raise ConfigError(f"q: expected {model.nq} finite joint coordinates (model.nq) for "
                          f"{robot.name}, got shape {np.shape(q)}")
    data = scratch_data(robot)
    scale = _scale(robot)
    _, _, gaps = residual(robot, data, qa, with_jac=False)
    worst = max(gaps, key=lambda g: max(g[1], g[2]), default=("", 0.0, 0.0))
    gap = max(worst[1], worst[2])
    if gap > GAP_TOL * max(1.0, scale):
        raise ClosureError(
            f"{robot.closures.source}: closure {worst[0]} is open at the given q: gap "
            f"{worst[1]:.3g} m, {worst[2]:.3g} rad (close the loops first, e.g. with "
            f"pinflex.solve_pose)"
        )
    vals = {}
    for jn in robot.actuated:
        j = model.joints[robot.joint_id(jn)]
        vals[jn] = (float(np.arctan2(qa[j.idx_q + 1], qa[j.idx_q])) if j.nq == 2 and j.nv == 1
                    else float(qa[j.idx_q]))
    return Pose(name, qa.copy(), vals, gap)
