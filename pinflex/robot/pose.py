"""Poses: actuated joints set, passive joints found by closing the loops.

Pinocchio 4.1 has no closure solver, and models are often drawn open at q = 0, so every
pose is found by a damped Newton (Levenberg-Marquardt) iteration on the closure
residuals with the actuated joints held, using Pinocchio's frame Jacobians. The
remaining gap is checked; a closure that cannot be closed is an error naming the pair.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.errors import ClosureError, ConfigError
from pinflex.io.package import MAX_POSE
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
    for k, v in pose.items():
        if k not in robot.actuated:
            raise ConfigError(
                f"pose: {k!r} is not an actuated joint (name_mot: {', '.join(robot.actuated)})"
            )
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ConfigError(f"pose: {k} = {v!r} is not a number [m or rad]")
        if not np.isfinite(v) or abs(v) > MAX_POSE:
            raise ConfigError(f"pose: {k} = {v!r} must be a finite number of at most "
                              f"{MAX_POSE:g} in size [m or rad]")
        vals[k] = float(v)
    return "custom", vals


def _set_joint(model: pin.Model, q: FloatArray, jid: int, value: float) -> None:
    j = model.joints[jid]
    if j.nq == 1:
        q[j.idx_q] = value
    elif j.nq == 2 and j.nv == 1:  # continuous joint: (cos, sin)
        q[j.idx_q] = np.cos(value)
        q[j.idx_q + 1] = np.sin(value)
    else:
        raise ConfigError(
            f"joint {model.names[jid]!r} has {j.nq} coordinates: cannot set one value"
        )


def residual(robot: Robot, data: pin.Data, q: FloatArray, with_jac: bool = True,
             target: Target | None = None,
             ) -> tuple[FloatArray, FloatArray | None, list[tuple[str, float, float]]]:
    """Closure residual (translations [m] then rotations [rad]), its Jacobian and gaps.

    Returns:
        residual (m,), Jacobian (m, nv) or None, and per closure (name, position gap [m],
        rotation gap [rad]).
    """
    model = robot.model
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    if with_jac:
        pin.computeJointJacobians(model, data, q)
    res, jac, gaps = [], [], []
    for a, b, kind in robot.closures.pairs:
        fa = robot.frame_id(a, "closure")
        fb = robot.frame_id(b, "closure")
        Ma, Mb = data.oMf[fa], data.oMf[fb]
        dp = Mb.translation - Ma.translation
        dr = Ma.rotation @ pin.log3(Ma.rotation.T @ Mb.rotation)
        gaps.append((f"[{a}, {b}]", float(np.linalg.norm(dp)),
                     float(np.linalg.norm(dr)) if kind == "6d" else 0.0))
        res.append(dp if kind == "3d" else np.concatenate([dp, dr]))
        if with_jac:
            Ja = pin.getFrameJacobian(model, data, fa, pin.LOCAL_WORLD_ALIGNED)
            Jb = pin.getFrameJacobian(model, data, fb, pin.LOCAL_WORLD_ALIGNED)
            J = Jb - Ja
            jac.append(J[:3] if kind == "3d" else J)
    if target is not None:
        fid = robot.frame_id(target.frame, "target")
        M = data.oMf[fid]
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED) if with_jac else None
        rpy = pin.rpy.matrixToRpy(M.rotation)
        Einv = np.linalg.pinv(pin.rpy.computeRpyJacobian(rpy, pin.LOCAL_WORLD_ALIGNED))
        for k, key in enumerate(TARGET_KEYS):
            if key not in target.values:
                continue
            v = float(target.values[key])
            if k < 3:
                e = M.translation[k] - v
                row = J[k] if J is not None else None
            else:
                e = float(np.angle(np.exp(1j * (rpy[k - 3] - v))))
                row = Einv[k - 3] @ J[3:] if J is not None else None
            res.append(np.array([e]))
            gaps.append((f"target {target.frame}.{key}", abs(e) if k < 3 else 0.0,
                         abs(e) if k >= 3 else 0.0))
            if row is not None:
                jac.append(row[None, :])
    r = np.concatenate(res) if res else np.zeros(0)
    Jm = (np.vstack(jac) if jac else np.zeros((0, model.nv))) if with_jac else None
    return r, Jm, gaps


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
        q0: starting configuration (default: the URDF zero configuration).
        max_iter: Newton iterations.

    Raises:
        ClosureError: a loop does not close, or a target cannot be reached; names the
            pair (or target component) and the remaining gap.
    """
    model = robot.model
    name, vals = pose_values(robot, pose)
    q = pin.neutral(model) if q0 is None else np.array(q0, dtype=float)
    target = pose if isinstance(pose, Target) else None
    if target is not None:
        robot.frame_id(target.frame, "target")
    held = np.zeros(model.nv, dtype=bool)
    neutral = pin.neutral(model)
    for jn in ([] if target is not None else robot.actuated):
        jid = robot.joint_id(jn)
        j = model.joints[jid]
        # An actuator the pose does not name is at its default (0, the URDF zero), never
        # at whatever a warm start (q0) left it.
        if jn in vals or j.nq <= 2:
            _set_joint(model, q, jid, vals.get(jn, 0.0))
            vals.setdefault(jn, 0.0)
        else:
            q[j.idx_q : j.idx_q + j.nq] = neutral[j.idx_q : j.idx_q + j.nq]
        held[j.idx_v : j.idx_v + j.nv] = True
    data = model.createData()
    free = ~held
    scale = cast("float | None", robot.cache.get("size"))
    if scale is None:
        scale = max(_size(robot, data, pin.neutral(model)), 1e-3)  # of the URDF zero pose
        robot.cache["size"] = scale
    lam = 1e-6
    r, J, gaps = residual(robot, data, q, target=target)
    w = _weights(robot, scale, target)
    cost = float(np.sum((w * r) ** 2))
    for _ in range(max_iter):
        # converged when every residual, rotations times the robot's size [m], is tiny
        if r.size == 0 or np.max(np.abs(w * r)) < 1e-12 * max(1.0, scale):
            break
        if J is None:
            break
        Jf = (w[:, None] * J)[:, free]
        g = Jf.T @ (w * r)
        H = Jf.T @ Jf
        while True:
            dv = np.zeros(model.nv)
            dv[free] = -np.linalg.solve(H + lam * (np.eye(H.shape[0]) + np.diag(np.diag(H))), g)
            qn = pin.integrate(model, q, dv)
            rn, Jn, gn = residual(robot, data, qn, target=target)
            cn = float(np.sum((w * rn) ** 2))
            if cn < cost:
                q, r, J, gaps, cost = qn, rn, Jn, gn, cn
                lam = max(lam / 10.0, 1e-12)
                break
            lam *= 10.0
            if lam > 1e12:
                break
        if lam > 1e12:
            break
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
    from pinflex.robot.limits import warn_outside_limits

    warn_outside_limits(robot, q, name)
    return Pose(name, q, {k: float(v) for k, v in vals.items()}, gap)


def _weights(robot: Robot, scale: float, target: Target | None = None) -> FloatArray:
    w = []
    for _, _, kind in robot.closures.pairs:
        w += [1.0] * 3 if kind == "3d" else [1.0] * 3 + [scale] * 3
    if target is not None:
        w += [1.0 if k in ("x", "y", "z") else scale for k in TARGET_KEYS if k in target.values]
    return np.array(w)


def _size(robot: Robot, data: pin.Data, q: FloatArray) -> float:
    pin.forwardKinematics(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    pts = np.array([f.translation for f in data.oMf])
    return float(np.linalg.norm(pts.max(0) - pts.min(0)))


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
    data = model.createData()
    scale = cast("float | None", robot.cache.get("size"))
    if scale is None:
        scale = max(_size(robot, data, pin.neutral(model)), 1e-3)
        robot.cache["size"] = scale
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
