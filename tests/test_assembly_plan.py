"""The assembly plan: made once from one pose's structure, it assembles every other pose of
the same topology with the same numbers as assembling from scratch; it refuses another
topology with a ModelError naming what differs; the rank tests stay per pose.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

import pinflex
from pinflex.core.assembly import (
    DENSE_MAX,
    Assembly,
    AssemblyPlan,
    assemble,
    closure_rows,
    dense,
    plan_for,
)
from pinflex.core.assembly.raw import raw_matrices
from pinflex.core.cache import BoundedCache
from pinflex.core.joints import revolute
from pinflex.core.sections import Material, rectangle
from pinflex.core.solvers.modal import solve
from pinflex.core.structure import GROUND, Attachment, Beam, Closure, Joint, Structure
from pinflex.errors import ModelError
from pinflex.options import Options
from pinflex.robot.pose import solve_pose
from pinflex.robot.structure import structure_at

FORMS = ("exact", "condensed")


@cache
def _robot(name: str) -> Any:
    return pinflex.load(name)


def _structures(name: str, **options: object) -> list[Structure]:
    """The structures of a bundled robot at its home pose and its named poses."""
    robot = _robot(name)
    opts = Options(**options)  # type: ignore[arg-type]
    poses = [None, *list(robot.flex.poses)[:2]]
    return [structure_at(robot, solve_pose(robot, p).q, opts) for p in poses]


def _same(a: Assembly, b: Assembly) -> None:
    """Identical numbers (to 1e-12 relative, they are in fact the same operations)."""
    for x, y in ((a.K, b.K), (a.M, b.M), (a.T, b.T)):
        assert sp.issparse(x) == sp.issparse(y)
        X, Y = dense(x), dense(y)
        assert X.shape == Y.shape
        assert np.abs(X - Y).max(initial=0.0) <= 1e-12 * np.abs(Y).max(initial=1.0)
    assert a.closure_rank == b.closure_rank
    assert a.free_coords == b.free_coords
    np.testing.assert_array_equal(a.elimination.masters, b.elimination.masters)
    np.testing.assert_allclose(a.mechanisms, b.mechanisms, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.mechanism_theta, b.mechanism_theta, rtol=0, atol=1e-12)
    fa = solve(a.K, a.M, 8, a.mechanisms).frequencies_hz
    fb = solve(b.K, b.M, 8, b.mechanisms).frequencies_hz
    np.testing.assert_allclose(fa, fb, rtol=1e-12)


CASES = [("stewart", {"reduce": 2}), ("fivebar", {"reduce": 2}), ("fivebar", {"reduce": False}),
         ("2prrr", {"reduce": 2}), ("3t1r", {"reduce": 2}), ("ur5flex", {"reduce": False})]


@pytest.mark.parametrize("name, options", CASES)
@pytest.mark.parametrize("formulation", FORMS)
def test_plan_of_one_pose_assembles_the_others_with_the_same_numbers(name, options, formulation):
    sts = _structures(name, **options)
    plan = AssemblyPlan.of(sts[0], formulation)
    for st in sts[1:] + sts[:1]:
        _same(assemble(st, formulation, plan=plan), assemble(st, formulation))


def test_projection_places_are_kept_per_split():
    """The dense projection's places are made once per elimination split and reused: the
    poses assembled twice through one plan (the second time from the kept places) have
    the numbers of a fresh assembly, and the plan keeps one entry per split seen."""
    sts = _structures("stewart", reduce=2)
    plan = AssemblyPlan.of(sts[0], "exact")
    splits = set()
    for st in sts + sts:
        a = assemble(st, plan=plan)
        _same(a, assemble(st))
        splits.add(a.elimination.slaves.tobytes())
    assert len(plan.projection._places) == len(splits)


@pytest.mark.parametrize("formulation", FORMS)
def test_sparse_path_with_a_plan(formulation):
    sts = _structures("fivebar", reduce=False, elements=20)
    plan = AssemblyPlan.of(sts[0], formulation)
    a = assemble(sts[1], formulation, plan=plan)
    assert a.n > DENSE_MAX and sp.issparse(a.K)
    _same(a, assemble(sts[1], formulation))


@pytest.mark.parametrize("name, options", [("stewart", {"reduce": 2}), ("2prrr", {"reduce": 2}),
                                           ("3t1r", {"reduce": 2}), ("fivebar", {"reduce": False})])
@pytest.mark.parametrize("formulation", FORMS)
def test_dense_projection_is_T_transpose_K_raw_T(name, options, formulation):
    """The block projection (through the tree coordinates, then the elimination) against
    the plain product over the raw coordinates, and T against the sparse tree map."""
    st = _structures(name, **options)[1]
    a = assemble(st, formulation)
    assert not sp.issparse(a.K)
    K_raw, M_raw = raw_matrices(st, a.layout, a.beam_mats)
    T = a.T
    for X, raw in ((a.K, K_raw), (a.M, M_raw)):
        ref = T.T @ (raw @ T)
        assert np.abs(X - 0.5 * (ref + ref.T)).max() <= 1e-12 * np.abs(ref).max()
        np.testing.assert_array_equal(X, X.T)  # exactly symmetric
    Tt = (a.builder.tree().T @ a.elimination.T).toarray()
    assert np.abs(T - Tt).max() <= 1e-14 * np.abs(Tt).max()
    np.testing.assert_array_equal(T, a.elimination.apply(a.builder.dense_tree()))


@pytest.mark.parametrize("name", ["stewart", "3t1r", "2prrr"])
def test_closure_rows_are_those_of_the_ports(name):
    """The closure rows, gathered from the plan, are exactly the ports' differences."""
    st = _structures(name, reduce=2)[1]
    plan = AssemblyPlan.of(st)
    builder = assemble(st, plan=plan).builder
    fast = plan.closures.rows(builder, plan.check(st))
    np.testing.assert_array_equal(fast, np.vstack(closure_rows(builder, st, builder.n_z)))


def test_plan_of_another_topology_is_refused():
    stewart = _structures("stewart", reduce=2)[0]
    fivebar = _structures("fivebar", reduce=2)[0]
    plan = AssemblyPlan.of(fivebar)
    with pytest.raises(ModelError, match="does not match its assembly plan: link #1"):
        assemble(stewart, plan=plan)
    # the same robot with links keeping more modes: other internal coordinates
    more = _structures("fivebar", reduce=3)[0]
    with pytest.raises(ModelError, match=r"link #1: \('distal_1'"):
        assemble(more, plan=plan)
    with pytest.raises(ModelError, match="'exact' formulation cannot assemble the 'condensed'"):
        assemble(fivebar, "condensed", plan=plan)
    # a joint made elastic: which coordinates are sprung is part of the plan
    j = fivebar.joints[1]
    sprung = replace(fivebar, joints=(fivebar.joints[0], replace(j, stiffness=np.ones(j.dof)),
                                      *fivebar.joints[2:]))
    with pytest.raises(ModelError, match=f"joint {j.name!r}: which coordinates have stiffness"):
        assemble(sprung, plan=plan)


def test_plan_still_validates_the_numbers_of_each_pose():
    st = _structures("fivebar", reduce=2)[0]
    plan = AssemblyPlan.of(st)
    j = st.joints[1]
    bad = replace(st, joints=(st.joints[0], replace(j, stiffness=np.full(j.dof, np.nan)),
                              *st.joints[2:]))
    with pytest.raises(ModelError, match="stiffness must be finite"):
        assemble(bad, plan=plan)


def test_plan_cache_keeps_one_plan_per_topology_and_formulation():
    sts = _structures("fivebar", reduce=2)
    cache = BoundedCache(8)
    plans = {id(plan_for(st, f, cache)) for st in sts for f in FORMS}
    assert len(plans) == 2 and len(cache) == 2
    more = _structures("fivebar", reduce=3)[0]
    assert plan_for(more, "exact", cache).key != plan_for(sts[0], "exact", cache).key
    _same(assemble(sts[1], plans=cache), assemble(sts[1]))


STEEL = Material.make(E=2.1e11, rho=7800.0, nu=0.3)


def _two_links(straight: bool) -> Structure:
    """Two links (R, R about z) whose tip is held at a point by a ball closure: bent, a
    rigid structure; straight (the tip at full reach), a singular pose with one mechanism."""
    x0, x1 = np.zeros(3), np.array([1.0, 0.0, 0.0])
    x2 = np.array([2.0, 0.0, 0.0]) if straight else np.array([1.0, 1.0, 0.0])
    z = np.array([0.0, 0.0, 1.0])

    def link(name: str, a: np.ndarray, b: np.ndarray) -> Beam:
        return Beam(name, np.linspace(a, b, 5), rectangle(0.02, 0.01), STEEL, "euler", z)

    beams = (link("one", x0, x1), link("two", x1, x2))
    joints = (Joint("r1", Attachment(GROUND, x0), Attachment("one", x0), revolute(z), np.zeros(1)),
              Joint("r2", Attachment("one", x1), Attachment("two", x1), revolute(z), np.zeros(1)))
    tip = (Closure("tip", Attachment("two", x2), Attachment(GROUND, x2), "3d"),)
    return Structure(beams, (), joints, tip, name="two links")


@pytest.mark.parametrize("formulation", FORMS)
def test_rank_test_is_made_at_every_pose(formulation):
    plan = AssemblyPlan.of(_two_links(straight=False), formulation)
    bent = assemble(_two_links(straight=False), formulation, plan=plan)
    singular = assemble(_two_links(straight=True), formulation, plan=plan)
    assert bent.mechanisms.shape[1] == 0
    assert singular.mechanisms.shape[1] == 1
    _same(singular, assemble(_two_links(straight=True), formulation))


@pytest.mark.parametrize("name", ["2prrr", "3t1r", "fivebar", "stewart", "ur5flex"])
@pytest.mark.parametrize("options", [{}, {"reduce": False}, {"formulation": "condensed"}])
def test_raw_rows_are_rows_of_the_dense_map(name: str, options: dict[str, Any]) -> None:
    # Assembly.raw_rows (what the error bounds and a map's mode tracking take at every
    # pose) is T[rows] @ Q without the dense map T: the same to rounding (its sums are
    # taken in another order), for every row set the library asks and any other, rows
    # given as numpy takes them (any order, repeated, negative, another integer type, a
    # mask).
    robot = pinflex.load(name)
    opts = Options(**options)
    s = structure_at(robot, solve_pose(robot, None).q, opts)
    a = assemble(s, opts.formulation, plans=robot.cache)
    T = np.asarray(dense(a.T))
    Q = np.random.default_rng(7).standard_normal((a.n, 5))
    ref = T @ Q
    picks = np.random.default_rng(3).permutation(T.shape[0])[: T.shape[0] // 3]
    for rows in (np.arange(T.shape[0]), a.layout.node_rows, np.sort(picks), picks[:1],
                 np.zeros(0, dtype=np.int64), np.concatenate([picks[:4], picks[2::-1]]),
                 np.array([-1, 0, -1]), picks[:6].astype(np.int32),
                 np.array([5]), np.array([5, 0], dtype=np.int32),  # the same bytes
                 np.arange(T.shape[0]) % 3 == 1):  # a mask
        got = a.raw_rows(Q, rows)
        assert got.shape == ref[rows].shape
        np.testing.assert_allclose(got, ref[rows], rtol=0.0,
                                   atol=1e-13 * max(1.0, float(np.abs(ref).max())))
        np.testing.assert_allclose(a.raw_rows(Q[:, 0], rows), ref[rows, 0], rtol=0.0,
                                   atol=1e-13 * max(1.0, float(np.abs(ref).max())))
