"""The closure Newton of many poses at once gives each pose its own answer, bit for bit.

``newton_many`` runs the damped Newton of every configuration of a batch together
(:mod:`pinflex.robot.newton`); ``solve_poses`` closes a map chunk's loops with it. The
reference of these tests is the configuration solved alone (a batch of one, the path of
``pinflex.solve_pose``, itself checked against a stored reference and closed forms in
tests/test_pose_reference.py and tests/test_pinocchio.py): a configuration's answer must
not change with the batch it is in, nor with where its rows sit in memory.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from conftest import THIRD_PARTY, require
from numpy.typing import NDArray
from test_third_party import write_flex

import pinflex
import pinflex.robot.newton as newton_module
from pinflex.errors import ClosureError, ConfigError
from pinflex.robot.newton import Problem, newton_many
from pinflex.robot.pose import Pose, Target, pose_values, solve_pose, solve_poses

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------- newton_many


def _rosenbrock(scale: float = 10.0) -> Problem:
    """Rosenbrock's function as least squares, r = [s (q1 - q0^2), 1 - q0]: minimum (1, 1).

    From (-1.2, 1), Gauss-Newton steps often raise the cost: the damping is raised and
    the step tried again (the path a rejected step takes).
    """
    def residuals(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        return np.stack([scale * (Q[:, 1] - Q[:, 0] ** 2), 1.0 - Q[:, 0]], axis=1)

    def jacobians(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        J = np.zeros((len(Q), 2, 2))
        J[:, 0, 0], J[:, 0, 1], J[:, 1, 0] = -2.0 * scale * Q[:, 0], scale, -1.0
        return J

    return Problem(residuals, jacobians, lambda Q, DV: Q + DV, np.ones(2), 1e-12, 200)


STARTS = np.array([[-1.2, 1.0], [0.5, 0.5], [2.0, -3.0], [1.0, 1.0], [-0.3, 4.0],
                   [3.0, 9.0], [0.0, 0.0]])


def _alone(problem: Problem, Q0: FloatArray) -> tuple[FloatArray, FloatArray, list[object]]:
    got = [newton_many(problem, q[None]) for q in Q0]
    return (np.vstack([g[0] for g in got]), np.vstack([g[1] for g in got]),
            [g[2][0] for g in got])


def test_a_batch_gives_each_configuration_its_answer_alone() -> None:
    p = _rosenbrock()
    Q, R, failed = newton_many(p, STARTS)
    Qa, Ra, fa = _alone(p, STARTS)
    np.testing.assert_array_equal(Q, Qa)
    np.testing.assert_array_equal(R, Ra)
    assert failed == fa == [None] * len(STARTS)
    # Rosenbrock's minimum (1, 1), closed form
    np.testing.assert_allclose(Q, 1.0, atol=1e-9)


def test_rejected_steps_are_taken_again_more_damped() -> None:
    # Counting the residual evaluations: more than one per Jacobian means some step was
    # rejected and tried again; the batch then still gives each its own answer.
    calls = {"r": 0, "J": 0}
    p = _rosenbrock()

    def residuals(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        calls["r"] += len(Q)
        return p.residuals(Q, index)

    def jacobians(Q: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        calls["J"] += len(Q)
        return p.jacobians(Q, index)

    counted = Problem(residuals, jacobians, p.step, p.w, p.tol, p.max_iter)
    Q = newton_many(counted, STARTS[:1])[0]
    assert calls["r"] > calls["J"] + 1
    np.testing.assert_array_equal(Q, newton_many(p, STARTS)[0][:1])
    # and in a batch (its retries of the rows whose step was rejected)
    calls.update(r=0, J=0)
    newton_many(counted, STARTS)
    assert calls["r"] > calls["J"] + len(STARTS)


def test_the_order_and_neighbours_of_a_batch_do_not_matter() -> None:
    p = _rosenbrock()
    rng = np.random.default_rng(3)
    ref = newton_many(p, STARTS)[0]
    for _ in range(5):
        order = rng.permutation(len(STARTS))
        extra = rng.uniform(-3, 3, (4, 2))
        Q = newton_many(p, np.vstack([extra, STARTS[order]]))[0][4:]
        np.testing.assert_array_equal(Q, ref[order])


def test_max_iter_bounds_the_jacobians() -> None:
    p = _rosenbrock()
    few = Problem(p.residuals, p.jacobians, p.step, p.w, p.tol, 2)
    Q, _, _ = newton_many(few, STARTS[:1])
    assert np.abs(Q - 1.0).max() > 1e-3  # two iterations do not reach (1, 1) from (-1.2, 1)
    np.testing.assert_array_equal(Q, newton_many(few, STARTS)[0][:1])


def test_a_singular_step_stops_that_configuration_only(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    # A matrix made singular (LAPACK's error) for the one start whose Gauss-Newton matrix
    # is large (J00 = -20 q0 = -600): it stops where it was, with the error; the others
    # are solved as alone.
    real = newton_module._solve

    def singular_when_large(A: FloatArray, b: FloatArray) -> FloatArray:
        if A[0, 0] > 1e5:
            raise np.linalg.LinAlgError("Singular matrix")
        return real(A, b)

    monkeypatch.setattr(newton_module, "_solve", singular_when_large)
    p = _rosenbrock()
    starts = np.vstack([STARTS[:3], [[30.0, 900.0]], STARTS[3:]])
    Q, R, failed = newton_many(p, starts)
    assert isinstance(failed[3], np.linalg.LinAlgError)
    assert [f is None for f in failed] == [True] * 3 + [False] + [True] * (len(STARTS) - 3)
    np.testing.assert_array_equal(Q[3], starts[3])
    Qa, Ra, fa = _alone(p, starts)
    np.testing.assert_array_equal(Q, Qa)
    np.testing.assert_array_equal(R, Ra)
    # a batch whose every configuration stops so
    big = np.array([[30.0, 900.0], [40.0, 1600.0]])
    Q, _, failed = newton_many(p, big)
    assert all(isinstance(f, np.linalg.LinAlgError) for f in failed)
    np.testing.assert_array_equal(Q, big)


def test_no_residual_rows_is_closed_at_once() -> None:
    p = Problem(lambda Q, i: np.zeros((len(Q), 0)), lambda Q, i: np.zeros((len(Q), 0, 2)),
                lambda Q, DV: Q + DV, np.ones(0), 1e-12, 200)
    Q, R, failed = newton_many(p, STARTS)
    np.testing.assert_array_equal(Q, STARTS)
    assert R.shape == (len(STARTS), 0) and failed == [None] * len(STARTS)


# ----------------------------------------------------------------------------- solve_poses


def _poses(robot: pinflex.Robot, k: int, spread: float) -> list[dict[str, float]]:
    """``k`` poses about the default one, each actuated joint moved by up to ``spread``."""
    base = pose_values(robot, None)[1]
    rng = np.random.default_rng(11)
    return [{j: base.get(j, 0.0) + float(rng.uniform(-spread, spread)) for j in robot.actuated}
            for _ in range(k)]


def _same(a: Pose | Exception, b: Pose | Exception) -> None:
    if isinstance(a, Exception) or isinstance(b, Exception):
        assert type(a) is type(b) and str(a) == str(b)
        return
    np.testing.assert_array_equal(a.q, b.q)
    assert a.gap == b.gap and a.actuated == b.actuated and a.name == b.name


def _solved_alone(robot: pinflex.Robot, pose: object) -> Pose | Exception:
    try:
        return solve_pose(robot, pose)  # type: ignore[arg-type]
    except (ClosureError, ConfigError) as exc:
        return exc


@pytest.mark.parametrize("name, spread", [("fivebar", 0.15), ("stewart", 0.03),
                                          ("2prrr", 0.05), ("3t1r", 0.02), ("ur5flex", 0.3)])
def test_solve_poses_is_solve_pose_bit_for_bit(name: str, spread: float) -> None:
    robot = pinflex.load(name)
    poses = _poses(robot, 12, spread)
    together = solve_poses(robot, poses)
    for pose, got in zip(poses, together, strict=True):
        _same(got, _solved_alone(robot, pose))
    # in other company and order
    again = solve_poses(robot, poses[::-1][:5] + _poses(robot, 3, 2 * spread))
    for pose, got in zip(poses[::-1][:5], again[:5], strict=True):
        _same(got, _solved_alone(robot, pose))


def _gepetto(tmp_path: Path, name: str) -> pinflex.Robot:
    """A Gepetto collection model as it is, with our flex.toml (tests/test_third_party.py)."""
    src = require(THIRD_PARTY) / name
    for f in ("robot.urdf", "robot.yaml"):
        shutil.copy(src / f, tmp_path / f)
    return pinflex.load(write_flex(tmp_path / "flex.toml", name).parent)


@pytest.mark.parametrize("name", ["robot_delta", "5bar_linkage", "5bar_linkage_iso3d"])
def test_models_of_others_bit_for_bit(name: str, tmp_path: Path) -> None:
    # the Gepetto collection's models as they are, with our flex.toml
    robot = _gepetto(tmp_path, name)
    poses = _poses(robot, 6, 0.1)
    for pose, got in zip(poses, solve_poses(robot, poses), strict=True):
        _same(got, _solved_alone(robot, pose))


def test_targets_of_one_frame_keep_their_own_values() -> None:
    # Poses with the same target keys share one Newton: each keeps its own values.
    robot = pinflex.load("2prrr")
    targets: list[object] = [Target("platform", {"x": x, "y": y})
                             for x, y in [(-0.2, 1.2), (0.2, 1.2), (0.0, 1.0), (0.0, 3.0)]]
    targets += [Target("platform", {"y": 1.1}), {"mot1": 0.01}, None, "nowhere"]
    together = solve_poses(robot, targets)  # type: ignore[arg-type]
    for pose, got in zip(targets, together, strict=True):
        _same(got, _solved_alone(robot, pose))
    assert isinstance(together[3], ClosureError) and "cannot be reached" in str(together[3])
    assert isinstance(together[-1], ConfigError) and "'nowhere'" in str(together[-1])
    x0 = together[0]
    assert isinstance(x0, Pose)
    assert x0.actuated != together[1].actuated  # type: ignore[union-attr]


def test_a_pose_that_does_not_close_fails_alone() -> None:
    robot = pinflex.load("stewart")
    poses = [{"mot_1": 0.01}, {"mot_1": 2.0}, {"mot_2": -0.01}]  # a leg 2 m longer
    got = solve_poses(robot, poses)
    assert isinstance(got[1], ClosureError) and "does not close" in str(got[1])
    for pose, g in zip(poses, got, strict=True):
        _same(g, _solved_alone(robot, pose))


def test_warm_starts_are_per_pose() -> None:
    robot = pinflex.load("fivebar")
    poses = _poses(robot, 4, 0.1)
    q0 = [solve_pose(robot, p).q + 1e-3 for p in poses]
    for pose, start, got in zip(poses, q0, solve_poses(robot, poses, q0), strict=True):
        _same(got, solve_pose(robot, pose, q0=start))
    with pytest.raises(ConfigError, match="q0: 3 starting configurations for 4 poses"):
        solve_poses(robot, poses, q0[:3])


def test_a_target_on_a_robot_without_closures_is_reached() -> None:
    """The UR5 has no loop: its target rows are the only ones, their Jacobians taken from
    the kinematics the closure rows (none) leave. The tool reaches the target point (the
    Newton stops at 1e-12 times the robot's size; asserted to 1e-9 m), alone and in a batch
    alike."""
    import pinocchio as pin

    robot = pinflex.load("ur5flex")
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, solve_pose(robot, None).q)
    fid = model.getFrameId("tool0")
    x0, z0 = (float(v) for v in data.oMf[fid].translation[[0, 2]])
    targets = [Target("tool0", {"x": x0 + dx, "z": z0}) for dx in (0.01, 0.03)]
    for target, got in zip(targets, solve_poses(robot, targets), strict=True):
        assert isinstance(got, Pose)
        _same(got, solve_pose(robot, target))
        pin.framesForwardKinematics(model, data, got.q)
        reached = data.oMf[fid].translation
        assert abs(reached[0] - target.values["x"]) < 1e-9
        assert abs(reached[2] - target.values["z"]) < 1e-9


def test_far_poses_stay_on_the_branch_the_model_is_drawn_in(
        caplog: pytest.LogCaptureFixture) -> None:
    """The five-bar with its motors turned by up to 0.8 rad: the tip where the distal links'
    circles meet above the elbows (the branch drawn; closed form: tests/opensees_models.py
    fivebar_points). The direct Newton from the URDF zero closed below them at 9 of these
    289 poses (the first frequency 36-37 % off, 2026-12-25); each is now solved again along
    the path of its motors from their zero (pinflex.robot.branch), and taken from there."""
    import pinocchio as pin
    from opensees_models import ROBOTS, fivebar_points

    robot = pinflex.load(ROBOTS / "fivebar")
    tool = robot.model.getFrameId("tool")
    values = np.linspace(-0.8, 0.8, 17)
    poses = [{"mot1": float(a), "mot2": float(b)} for a in values for b in values]
    with caplog.at_level("INFO", logger="pinflex.robot.branch"):
        got = solve_poses(robot, poses)
    data = robot.model.createData()
    for pose, p in zip(poses, got, strict=True):
        assert isinstance(p, Pose)
        pin.framesForwardKinematics(robot.model, data, p.q)
        np.testing.assert_allclose(data.oMf[tool].translation,
                                   fivebar_points(pose["mot1"], pose["mot2"])["P"], atol=1e-9)
    assert caplog.text.count("another assembly branch") == 9
    # one pose alone: the same configuration as among the others
    flip = 12  # mot1 = -0.8, mot2 = 0.4 rad: one of the nine
    _same(solve_pose(robot, poses[flip]), got[flip])


def _walked(robot: pinflex.Robot, pose: dict[str, float], steps: int) -> FloatArray:
    """The configuration at the end of the straight path of ``pose``'s actuators from their
    zero (its loops closed), in ``steps`` steps, each closed from the last (warm starts:
    not checked again)."""
    q = solve_pose(robot, {}).q
    for k in range(1, steps + 1):
        q = solve_pose(robot, {j: v * k / steps for j, v in pose.items()}, q0=q).q
    return q


def _on_the_walks(robot: pinflex.Robot, poses: list[dict[str, float]],
                  got: Sequence[object]) -> None:
    """Each pose's joints where the path walked in 256 steps leaves them, within 1e-9 m."""
    from pinflex.robot.branch import joint_origins

    for pose, p in zip(poses, got, strict=True):
        assert isinstance(p, Pose)
        walked = joint_origins(robot, _walked(robot, pose, 256))
        np.testing.assert_allclose(joint_origins(robot, p.q), walked, atol=1e-9)


def test_far_poses_of_a_robot_with_free_motions_follow_the_path(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """The Gepetto Delta as it is: its loops leave it three free motions (the joint spheres
    spin), which move no joint. Its Newton from the URDF zero closed 1.1-12 cm (a joint)
    away from the path of its motors at these six poses of a 5 x 5 grid within 0.6 rad (on
    a 12.5 cm robot; its first 4 frequencies 6-24 % off, 2026-12-25), where the check
    skipped robots with free motions. From the actuators' zero closed (now every pose's
    start) at four, which the check now replaces. Reference: the path walked in 256 steps
    (one in 1024 steps ends within 1e-9 m of it)."""
    robot = _gepetto(tmp_path, "robot_delta")
    poses = [{"mot1_rod1": a, "mot1_rod2": b}
             for a, b in [(0.0, -0.6), (0.3, -0.6), (0.3, -0.3), (0.0, 0.6), (0.3, 0.6),
                          (0.6, -0.3)]]
    with caplog.at_level("INFO", logger="pinflex.robot.branch"):
        got = solve_poses(robot, poses)
    assert caplog.text.count("another assembly branch") == 4
    _on_the_walks(robot, poses, got)


def test_paths_start_from_the_loops_closed_not_from_the_urdf_zero(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """The Gepetto 5-bar is drawn with its loop open (1.6 rad and 0.15 m from closed). A
    path's first step closed from there ended with its tip on the other side (0.89 m
    away; the first 4 frequencies 56-62 % off) at the first two poses, whose direct solves
    were right; the last two's direct solves were off too (0.86 m, 98-100 %), the last within
    one step of the actuators' zero (no path checks it). Poses and paths now start from
    the actuators' zero closed (pinflex.robot.branch.start), and all four are right at
    once. Reference: the path walked in 256 steps from there (one in 1024
    steps ends within 2e-12 m of it)."""
    robot = _gepetto(tmp_path, "5bar_linkage")
    poses = [{"mot1": 0.5, "mot2": 0.66}, {"mot1": -0.75, "mot2": -0.6},
             {"mot1": 0.3, "mot2": 0.24}, {"mot1": 0.24, "mot2": 0.18}]
    with caplog.at_level("INFO", logger="pinflex.robot.branch"):
        got = solve_poses(robot, poses)
    assert "another assembly branch" not in caplog.text
    _on_the_walks(robot, poses, got)


def _target_walked(robot: pinflex.Robot, target: Target, steps: int) -> FloatArray:
    """The configuration at the end of the straight path of a target from where the
    actuators' zero (its loops closed) puts its frame, in ``steps`` steps, each closed
    from the last (warm starts: not checked again)."""
    import pinocchio as pin

    q = solve_pose(robot, {}).q
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    M = data.oMf[robot.model.getFrameId(target.frame)]
    at = {"x": M.translation[0], "y": M.translation[1], "z": M.translation[2],
          "yaw": pin.rpy.matrixToRpy(M.rotation)[2]}
    for k in range(1, steps + 1):
        values = {key: at[key] + (v - at[key]) * k / steps for key, v in target.values.items()}
        q = solve_pose(robot, Target(target.frame, values), q0=q).q
    return q


def test_targets_follow_the_path_from_the_actuators_zero(tmp_path: Path) -> None:
    """A target's Newton moves the actuators too. From the URDF zero it ended on another
    configuration than the target's path from the actuators' zero: the Gepetto Delta's
    effector (a model drawn with its loops open) at these three places, 0.5-3.2 cm (a
    joint) away and the first 4 frequencies 18-77 % off, the first where the actuators'
    zero itself puts it; the 3T1R's platform 0.59 m away, 96 % off (of 40 random targets,
    28 of the Delta's 31 and 15 of the 3T1R's 37 with a clear reference, 2026-12-25).
    Targets now start from the actuators' zero closed and are checked along their path
    (pinflex.robot.branch). Reference: the path walked in 256 or 128 steps (walks in 128
    and 512 steps end within 3e-13 m of each other)."""
    from pinflex.robot.branch import joint_origins

    delta = _gepetto(tmp_path, "robot_delta")
    tri = pinflex.load("3t1r")
    for robot, target, steps in [
            (delta, Target("effector", {"y": 0.003, "z": -0.049}), 256),
            (delta, Target("effector", {"y": 0.022, "z": -0.039}), 256),
            (delta, Target("effector", {"y": -0.013, "z": -0.046}), 256),
            (tri, Target("platform", {"x": 0.125, "y": -0.094, "z": -0.047, "yaw": -1.554}),
             128)]:
        got = solve_pose(robot, target)
        walked = joint_origins(robot, _target_walked(robot, target, steps))
        np.testing.assert_allclose(joint_origins(robot, got.q), walked, atol=1e-9)


def test_walks_that_never_agree_are_said(monkeypatch: pytest.MonkeyPatch,
                                         caplog: pytest.LogCaptureFixture) -> None:
    """Where no two walks of a path agree (it passes where branches meet), the finest is
    taken and a warning says so, naming the two last step counts. Made here by walks that
    end on the five-bar's two branches in turn (its flip pose: tests above)."""
    import dataclasses

    import pinflex.robot.branch as branch
    from pinflex.robot.pose import _solved

    robot = pinflex.load("fivebar")
    pose = {"mot1": -0.8, "mot2": 0.4}  # 4 steps of 0.25 rad
    right = solve_pose(robot, pose)
    wrong = _solved(robot, [pose], None, 200)[0]  # the direct solve, unchecked
    assert isinstance(wrong, Pose)

    def walk(robot: pinflex.Robot, out: list[object], ways: object, far: dict[int, int],
             solve: object) -> dict[int, Pose]:
        # 4, 16, 64 steps: the drawn branch; 8, 32: the other
        return {i: dataclasses.replace(right if (n.bit_length() % 2) else wrong, name="custom")
                for i, n in far.items()}

    monkeypatch.setattr(branch, "_walk", walk)
    with caplog.at_level("INFO", logger="pinflex.robot.branch"):
        got = solve_poses(robot, [pose])[0]
    assert "in 32 and 64 steps end on different assembly branches" in caplog.text
    assert caplog.records[-1].levelname == "WARNING"
    assert isinstance(got, Pose)
    np.testing.assert_array_equal(got.q, right.q)


def test_joints_compared_are_those_free_motions_leave_in_place(tmp_path: Path) -> None:
    """What two assemblies are compared on: the 2-PRRR's free motions swing its arms
    (every joint past the hips moves), the Gepetto Delta's spin its joint spheres (no
    joint moves); the five-bar has none."""
    from pinflex.robot.pose import _compared_joints

    robot = pinflex.load("2prrr")
    q = solve_pose(robot, {"mot1": 0.1}).q
    kept = [robot.model.names[int(j)] for j in _compared_joints(robot, [q]).nonzero()[0]]
    assert kept == ["universe", "mot1", "hip_1", "mot2", "hip_2"]
    delta = _gepetto(tmp_path, "robot_delta")
    q = solve_pose(delta, {"mot1_rod1": 0.3, "mot1_rod2": -0.3}).q
    assert _compared_joints(delta, [q, pinflex.solve_pose(delta).q]).all()
    fivebar = pinflex.load("fivebar")
    assert _compared_joints(fivebar, [solve_pose(fivebar).q]).all()
