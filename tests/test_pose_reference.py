"""The per-pose path (solve_pose, pose_at, structure_at) against a stored reference.

``tests/data/pose_reference.json`` holds, for bundled robots at several poses and
options, the configuration ``q`` the loop closure finds and the structure built there
(node positions, joint axes and points, rigid parts, closures), the messages of refused
inputs and the joint-limit warnings, as the plain (uncached, per-frame) implementation
gave them before the per-pose path was made fast. The fast path must give the same ``q``
and the same structure to 1e-12, from a fresh robot and from one warmed by other poses,
and the same messages. Regenerate only when a change of the numbers is intended, with
the tree whose numbers are the reference:

    PYTHONPATH=<tree> python tests/test_pose_reference.py
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pinflex
from pinflex.errors import PinflexError
from pinflex.options import Options
from pinflex.robot.bundled import find_bundled
from pinflex.robot.pose import Target, pose_at, solve_pose
from pinflex.robot.sizes import check_finite, check_memory
from pinflex.robot.structure import structure_at

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "tests" / "data" / "pose_reference.json"
TOL = 1e-12

# Beam fields that depend on the pose (the others are the link's, built once in its frame).
BEAM_FIELDS = ("name", "nodes", "theory", "z_ref", "x_ref", "mass_model", "axes", "n_internal",
               "kind")


def _plain(x: Any) -> Any:
    """A structure as JSON values (arrays as nested lists, dataclasses as dicts)."""
    if isinstance(x, np.ndarray):
        return {"array": x.tolist(), "shape": list(x.shape)}
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        names = BEAM_FIELDS if type(x).__name__ == "Beam" else [
            f.name for f in dataclasses.fields(x)]
        return {"type": type(x).__name__, **{n: _plain(getattr(x, n)) for n in names}}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


def _stewart_poses() -> list[dict[str, float]]:
    rng = np.random.default_rng(7)
    return [{f"mot_{i}": float(v) for i, v in enumerate(rng.uniform(-0.03, 0.03, 6), 1)}]


def _two_motors(scale: float, seed: int) -> list[dict[str, float]]:
    rng = np.random.default_rng(seed)
    return [{"mot1": float(a), "mot2": float(b)} for a, b in rng.uniform(-scale, scale, (2, 2))]


def _cases() -> list[tuple[str, str, list[Any], Options]]:
    """(case name, robot, poses solved in this order, options)."""
    locked = Options(stiffness={"elbow_1": "locked", "mot1": 3.0e4})
    return [
        ("stewart", "stewart", ["home", "raised", *_stewart_poses()], Options()),
        ("stewart_full", "stewart", ["raised"], Options(reduce=False, elements=3)),
        ("fivebar", "fivebar", ["home", "offset", *_two_motors(0.15, 3)], Options()),
        ("fivebar_locked", "fivebar", ["offset"], locked),
        ("fivebar_target", "fivebar",
         [Target("tool", {"x": -0.03, "y": 0.46}), Target("tool", {"x": 0.02, "yaw": 0.05})],
         Options(reduce=False)),
        ("2prrr", "2prrr", ["home", *_two_motors(0.05, 5)], Options()),
        ("3t1r", "3t1r", ["home", {"mot1": 0.02, "mot2": -0.01, "mot3": 0.015, "mot4": 0.0}],
         Options()),
        ("ur5flex", "ur5flex", ["home", "zero"], Options(beam="timoshenko")),
        ("fivebar_mjcf", str(ROOT / "tests" / "data" / "fivebar_mjcf"), [None], Options()),
    ]


def _errors() -> list[tuple[str, Callable[[], object]]]:
    """Refused inputs of the per-pose path: (label, call)."""
    fb = pinflex.load("fivebar")
    st = pinflex.load("stewart")
    q = solve_pose(fb, "offset").q
    return [
        ("unknown pose", lambda: solve_pose(fb, "nowhere")),
        ("not actuated", lambda: solve_pose(fb, {"elbow_1": 0.1})),
        ("not a number", lambda: solve_pose(fb, {"mot1": "a"})),
        ("too large", lambda: solve_pose(fb, {"mot1": 1e9})),
        ("2prrr unreachable",
         lambda: solve_pose(pinflex.load("2prrr"), {"mot1": 5.0, "mot2": -5.0})),
        ("stewart unreachable", lambda: solve_pose(st, {"mot_1": 2.0})),
        ("target unreachable", lambda: solve_pose(fb, Target("tool", {"x": 5.0}))),
        ("target frame", lambda: solve_pose(fb, Target("nowhere", {"x": 0.0}))),
        ("q shape", lambda: pose_at(fb, np.zeros(3))),
        ("q open", lambda: pose_at(fb, np.zeros(fb.model.nq) + 0.1)),
        ("stiffness joint", lambda: structure_at(fb, q, Options(stiffness={"nope": 1.0}))),
    ]


def _message(e: PinflexError) -> str:
    """The error's type and message, the robots' directories written as ``<robots>``."""
    text = f"{type(e).__name__}: {e}"
    return text.replace(str(Path(str(find_bundled("fivebar"))).parent), "<robots>")


def _limit_lines() -> dict[str, list[list[str]]]:
    """outside_limits at random configurations (passive angles wound by turns included)."""
    from pinflex.robot.limits import outside_limits

    out = {}
    rng = np.random.default_rng(11)
    for name in ("fivebar", "2prrr", "3t1r", "ur5flex", "stewart"):
        robot = pinflex.load(name)
        out[name] = [outside_limits(robot, rng.uniform(-8.0, 8.0, robot.model.nq))
                     for _ in range(4)]
    return out


def snapshot() -> dict[str, Any]:
    """What the per-pose path gives for every case (fresh robots), the error messages and
    the joint-limit lines."""
    out: dict[str, Any] = {"cases": {}, "errors": {}, "limits": _limit_lines()}
    for case, name, poses, opts in _cases():
        robot = pinflex.load(name)
        rows = []
        for p in poses:
            pose = solve_pose(robot, p)
            s = structure_at(robot, pose.q, opts)
            check_finite(s)
            check_memory(s, robot.name)
            again = pose_at(robot, pose.q)
            rows.append({"q": pose.q.tolist(), "actuated": pose.actuated, "name": pose.name,
                         "gap_at": again.gap, "structure": _plain(s)})
        out["cases"][case] = rows
    for label, call in _errors():
        try:
            call()
        except PinflexError as e:
            out["errors"][label] = _message(e)
        else:
            out["errors"][label] = None
    return out


def _compare(got: Any, ref: Any, where: str) -> None:
    if isinstance(ref, dict) and "array" in ref:
        a = np.asarray(ref["array"], dtype=float).reshape(ref["shape"])
        assert got["shape"] == ref["shape"], where
        np.testing.assert_allclose(np.asarray(got["array"], dtype=float).reshape(got["shape"]),
                                   a, rtol=0, atol=TOL * max(1.0, float(np.abs(a).max(
                                       initial=0.0))), err_msg=where)
    elif isinstance(ref, dict):
        assert set(got) == set(ref), where
        for k in ref:
            _compare(got[k], ref[k], f"{where}.{k}")
    elif isinstance(ref, list):
        assert len(got) == len(ref), where
        for i, (g, r) in enumerate(zip(got, ref, strict=True)):
            _compare(g, r, f"{where}[{i}]")
    elif isinstance(ref, float):
        assert got == pytest.approx(ref, rel=0, abs=TOL * max(1.0, abs(ref))), where
    else:
        assert got == ref, where


@pytest.fixture(scope="module")
def reference() -> dict[str, Any]:
    return json.loads(REFERENCE.read_text())


@pytest.mark.parametrize("case", [c[0] for c in _cases()])
def test_same_q_and_structure_as_the_plain_path(reference, case):
    """q (1e-12) and the structure (nodes, axes, points, parts) equal the reference, from a
    fresh robot; then again on the same robot with the poses in reverse order (warm)."""
    _, name, poses, opts = next(c for c in _cases() if c[0] == case)
    ref = reference["cases"][case]
    robot = pinflex.load(name)
    order = list(range(len(poses))) + list(reversed(range(len(poses))))
    for i in order:
        pose = solve_pose(robot, poses[i])
        s = structure_at(robot, pose.q, opts)
        check_finite(s)
        check_memory(s, robot.name)
        again = pose_at(robot, pose.q)
        got = {"q": pose.q.tolist(), "actuated": pose.actuated, "name": pose.name,
               "gap_at": again.gap, "structure": _plain(s)}
        np.testing.assert_allclose(pose.q, ref[i]["q"], rtol=0, atol=TOL)
        _compare(got, ref[i], f"{case}[{i}]")


def test_error_messages_unchanged(reference):
    got = {label: None for label, _ in _errors()}
    for label, call in _errors():
        with pytest.raises(PinflexError) as e:
            call()
        got[label] = _message(e.value)
    assert got == reference["errors"]


def test_limit_lines_unchanged(reference):
    assert _limit_lines() == reference["limits"]


def test_scratch_data_per_thread_and_not_pickled():
    """The per-pose Pinocchio data is one per thread, and a pickled Robot carries none
    (its copy makes its own and gives the same pose and structure)."""
    import pickle
    import threading

    from pinflex.robot.kinematics import scratch_data

    robot = pinflex.load("fivebar")
    pose = solve_pose(robot, "offset")
    here = scratch_data(robot)
    assert scratch_data(robot) is here
    there: list[object] = []
    th = threading.Thread(target=lambda: there.append(scratch_data(robot)))
    th.start()
    th.join()
    assert there[0] is not here
    copy = pickle.loads(pickle.dumps(robot))
    assert all(v.data is None for k, v in copy.cache.items()
               if isinstance(k, tuple) and k[0] == "pinocchio data")
    again = solve_pose(copy, "offset")
    np.testing.assert_array_equal(again.q, pose.q)
    _compare(_plain(structure_at(copy, again.q)), _plain(structure_at(robot, pose.q)), "copy")


if __name__ == "__main__":
    REFERENCE.write_text(json.dumps(snapshot(), indent=None, separators=(",", ":")) + "\n")
    print(f"wrote {REFERENCE} ({REFERENCE.stat().st_size} bytes)", file=sys.stderr)
