"""Many poses at once: ``assemble_many`` and ``Analyzer.modes_many`` give each pose's answer.

The batched path does the dense assembly's arithmetic for all poses of one plan together
(:mod:`pinflex.core.assembly.batch`); what a pose gives must not change, bit for bit, and
must not depend on the poses beside it. The reference of every test here is the pose-by-pose
path (``assemble``, ``pinflex.modes``), itself checked against OpenSees and closed forms
elsewhere (tests/test_opensees.py, tests/test_trust.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import pinflex
from pinflex.analysis import reduction_sizing
from pinflex.core.assembly import assemble, batch
from pinflex.core.assembly.batch import assemble_many
from pinflex.core.autoreduce import sized_trial
from pinflex.core.solvers.batch import solve_many
from pinflex.core.solvers.modal import MODAL_BLOCK_MIN, solve
from pinflex.errors import ClosureError, ConfigError
from pinflex.options import make_options
from pinflex.robot.pose import pose_values, solve_pose
from pinflex.robot.structure import structure_at

ROBOTS = ("fivebar", "stewart", "2prrr", "3t1r", "ur5flex")


def _poses(robot: pinflex.Robot, k: int = 4) -> list[dict[str, float]]:
    """``k`` poses about the default one: each actuated joint moved a little, differently."""
    base = pose_values(robot, None)[1]
    return [{j: base.get(j, 0.0) + 0.01 * ((i + 2 * n) % 3 - 1)
             for n, j in enumerate(robot.actuated)} for i in range(k)]


def _structures(robot: pinflex.Robot, opts: Any, n: int = 6) -> list[Any]:
    ss = [structure_at(robot, solve_pose(robot, p).q, opts) for p in _poses(robot)]
    if opts.reduction == "auto":
        sizing = reduction_sizing(robot, n, opts)
        if sizing:  # what solve_structures assembles: each pose's sized trial
            ss = [sized_trial(s, sizing)[0] for s in ss]
    return ss


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("options", [{}, {"reduce": False}, {"reduce": 2},
                                     {"formulation": "condensed"}])
def test_assemble_many_is_assemble_bit_for_bit(name: str, options: dict[str, Any]) -> None:
    robot = pinflex.load(name)
    opts = make_options(None, **options)
    ss = _structures(robot, opts)
    together = assemble_many(ss, opts.formulation, robot.cache)
    assert len(together) == len(ss)
    for s, b in zip(ss, together, strict=True):
        a = assemble(s, opts.formulation, plans=robot.cache)
        assert b.structure is s
        for what in ("K", "M", "T", "mechanisms", "mechanism_theta"):
            x, y = np.asarray(getattr(a, what).todense() if hasattr(getattr(a, what), "todense")
                              else getattr(a, what)), getattr(b, what)
            y = np.asarray(y.todense() if hasattr(y, "todense") else y)
            np.testing.assert_array_equal(x, y, err_msg=f"{name} {options}: {what}")
        np.testing.assert_array_equal(a.builder.V, b.builder.V)
        np.testing.assert_array_equal(a.q_scale, b.q_scale)
        assert a.closure_rank == b.closure_rank and a.length == b.length
        for link, m in a.beam_mats.items():
            np.testing.assert_array_equal(np.asarray(m.K), np.asarray(b.beam_mats[link].K))
            np.testing.assert_array_equal(np.asarray(m.M), np.asarray(b.beam_mats[link].M))


def test_assemble_many_does_not_depend_on_the_poses_beside() -> None:
    robot = pinflex.load("stewart")
    opts = make_options(None, reduce=False)
    ss = _structures(robot, opts)
    alone = assemble_many(ss[2:3], "exact", robot.cache)[0]
    among = assemble_many(ss, "exact", robot.cache)[2]
    np.testing.assert_array_equal(alone.K, among.K)
    np.testing.assert_array_equal(alone.M, among.M)


@pytest.mark.parametrize("name, options", [
    ("fivebar", {}), ("stewart", {}), ("2prrr", {}), ("3t1r", {"reduce": False}),
    ("fivebar", {"formulation": "condensed"}),
])
def test_modes_many_is_modes(name: str, options: dict[str, Any]) -> None:
    robot = pinflex.load(name)
    poses = _poses(robot)
    an = pinflex.Analyzer(robot, n=6, options=make_options(None, **options))
    got = an.modes_many(poses)
    for p, res in zip(poses, got, strict=True):
        ref = pinflex.modes(robot, p, n=6, **options)
        assert isinstance(res, pinflex.ModalResult)
        np.testing.assert_array_equal(res.frequencies_hz, ref.frequencies_hz)
        np.testing.assert_array_equal(res.error_estimate, ref.error_estimate)
        np.testing.assert_array_equal(res.shapes, ref.shapes)
        np.testing.assert_array_equal(res.q, ref.q)
        assert res.n_mechanisms == ref.n_mechanisms


def test_modes_many_failed_poses() -> None:
    robot = pinflex.load("stewart")
    an = pinflex.Analyzer(robot, n=4)
    far = {"mot_1": 1.0}  # a leg 1 m longer: its loop does not close
    with pytest.raises(ClosureError, match="does not close"):
        an.modes_many([{}, far])
    got = an.modes_many([{}, far, {"mot_1": 0.01}], errors="return")
    assert isinstance(got[1], ClosureError)
    assert isinstance(got[0], pinflex.ModalResult) and isinstance(got[2], pinflex.ModalResult)
    np.testing.assert_array_equal(got[2].frequencies_hz,
                                  pinflex.modes(robot, {"mot_1": 0.01}, n=4).frequencies_hz)
    with pytest.raises(ConfigError, match="errors = 'skip' is unknown; valid: raise, return"):
        an.modes_many([{}], errors="skip")
    assert an.modes_many([]) == []


def test_assemble_many_of_poses_in_two_partitions_and_in_turns(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # The 6-UPS over the benchmark's grid (benchmarks/bench_speed.py): its closure
    # elimination picks two master-slave partitions (measured), assembled apart; with a
    # cache bound of one pose, each partition's poses are projected one at a time, and with
    # a memory bound of one pose, assembled one at a time: the same numbers.
    robot = pinflex.load("stewart")
    opts = make_options(None, reduce=False)
    grid = np.linspace(-0.02, 0.02, 6)
    ss = [structure_at(robot, solve_pose(robot, {"mot_1": a, "mot_2": b}).q, opts)
          for a in grid for b in grid]
    ref = [assemble(s, "exact", plans=robot.cache) for s in ss]
    assert len({a.elimination.slaves.tobytes() for a in ref}) == 2
    together = assemble_many(ss, "exact", robot.cache)
    monkeypatch.setattr(batch, "CACHE_BYTES", 1)  # projected one pose at a time
    turns = assemble_many(ss, "exact", robot.cache)
    monkeypatch.setattr(batch, "BATCH_BYTES", 1)
    for got in (together, turns, assemble_many(ss, "exact", robot.cache)):
        for a, b in zip(ref, got, strict=True):
            np.testing.assert_array_equal(a.K, b.K)
            np.testing.assert_array_equal(a.M, b.M)
            np.testing.assert_array_equal(a.T, b.T)
            np.testing.assert_array_equal(a.elimination.slaves, b.elimination.slaves)


@pytest.mark.parametrize("name", ROBOTS)
def test_solve_many_is_solve_bit_for_bit(name: str) -> None:
    """The eigensolves of many poses together give each pose's pairs, bit for bit; a model
    without a modal block (the UR5's 7 modal rows) is left to solve (None), and one with
    mechanisms (the 2-PRRR) is never given to it."""
    robot = pinflex.load(name)
    opts = make_options(None)
    asms = [assemble(s, opts.formulation, plans=robot.cache) for s in _structures(robot, opts)]
    got = solve_many(np.stack([np.asarray(a.K) for a in asms]),
                     np.stack([np.asarray(a.M) for a in asms]), 6)
    for a, e in zip(asms, got, strict=True):
        if a.mechanisms.shape[1]:
            continue  # never given to solve_many (analysis.eigens)
        ref = solve(a.K, a.M, 6, a.mechanisms, check_symmetric=False)
        K = np.asarray(a.K)
        modal = np.count_nonzero((np.count_nonzero(K, axis=1) == 1) & (K.diagonal() > 0))
        if e is None:  # no modal block (fewer modal rows than solve's path takes)
            assert modal < MODAL_BLOCK_MIN, name
            continue
        np.testing.assert_array_equal(e.omega2, ref.omega2)
        np.testing.assert_array_equal(e.shapes, ref.shapes)


def test_solve_many_leaves_the_odd_poses_alone() -> None:
    """A pose of another block pattern is solved in its own group, with solve's pairs; a
    boundary block that is not positive definite gives None (solve shifts it)."""
    robot = pinflex.load("fivebar")
    opts = make_options(None)
    asms = [assemble(s, opts.formulation, plans=robot.cache) for s in _structures(robot, opts)]
    K = np.stack([np.asarray(a.K) for a in asms])
    M = np.stack([np.asarray(a.M) for a in asms])
    modal = np.flatnonzero((np.count_nonzero(K[0], axis=1) == 1) & (K[0].diagonal() > 0))
    boundary = np.setdiff1d(np.arange(K.shape[1]), modal)
    c = 1e-3 * K[1][modal[0], modal[0]]  # a modal row coupled: one boundary row more
    K[1][modal[0], boundary[0]] = K[1][boundary[0], modal[0]] = c
    K[2][np.ix_(boundary, boundary)] *= -1.0  # not positive definite
    got = solve_many(K, M, 4)
    assert got[2] is None
    for k in (0, 1, 3):
        ref, e = solve(K[k], M[k], 4, check_symmetric=False), got[k]
        assert e is not None
        np.testing.assert_array_equal(e.omega2, ref.omega2)
        np.testing.assert_array_equal(e.shapes, ref.shapes)
    assert not np.array_equal(got[1].omega2, got[0].omega2)  # type: ignore[union-attr]
