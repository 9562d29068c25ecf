"""Automatic reduction (the default): every mode's stated error bound holds against the
full mesh as given (reduce=False), on the bundled robots and on a finely meshed one.

The reference numbers are pinflex's own full-mesh answers (the full mesh is validated
against OpenSeesPy and closed forms elsewhere): what is checked is the inequality
|f_auto / f_full - 1| <= error_estimate, an invariant, not a copied value.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import pinflex
from pinflex.core.autoreduce import TOLERANCE
from pinflex.errors import ConfigError


def _check(robot: pinflex.Robot, n: int = 10, **kw: object) -> pinflex.ModalResult:
    full = pinflex.modes(robot, n=n, reduce=False, **kw)  # type: ignore[arg-type]
    auto = pinflex.modes(robot, n=n, **kw)  # type: ignore[arg-type]
    assert auto.frequencies_hz.size == full.frequencies_hz.size
    err = np.abs(auto.frequencies_hz / full.frequencies_hz - 1)
    assert np.all(err <= auto.error_estimate + 1e-12), (err, auto.error_estimate)
    assert np.all(auto.error_estimate <= TOLERANCE)
    return auto


@pytest.mark.parametrize("name", sorted(pinflex.bundled_robots()))
def test_auto_bound_holds_on_bundled_robots(name: str) -> None:
    _check(pinflex.load(name))


@pytest.mark.parametrize("name", ["stewart", "fivebar"])
def test_auto_bound_holds_with_20_elements_per_link(name: str) -> None:
    auto = _check(pinflex.load(name), elements=20)
    assert auto.dofs < pinflex.modes(pinflex.load(name), n=10, elements=20,
                                     reduce=False).dofs


def test_fixed_reduction_states_its_bound() -> None:
    """reduce=K keeps its meaning (K modes per link) and states a bound that holds."""
    robot = pinflex.load("stewart")
    full = pinflex.modes(robot, n=10, elements=10, reduce=False)
    for k in (0, 2, 5):
        red = pinflex.modes(robot, n=10, elements=10, reduce=k)
        err = np.abs(red.frequencies_hz / full.frequencies_hz - 1)
        assert np.all(err <= red.error_estimate + 1e-12)
        assert np.all(red.error_estimate > 0)


def test_full_mesh_states_zero() -> None:
    res = pinflex.modes(pinflex.load("fivebar"), n=4, reduce=False)
    assert np.all(res.error_estimate == 0.0)


@pytest.mark.parametrize("bad", [True, -1, 1.5, "fast", [2]])
def test_reduce_values_refused(bad: object) -> None:
    with pytest.raises(ConfigError, match="reduce") as e:
        pinflex.Options(reduce=bad)  # type: ignore[arg-type]
    assert "auto" in str(e.value) and "\n" not in str(e.value)


def test_reduce_values_accepted() -> None:
    assert pinflex.Options().reduce == "auto"
    assert pinflex.Options(reduce=None).reduce == "auto"
    assert pinflex.Options(reduce=False).reduce is False
    assert pinflex.Options(reduce=0).reduce == 0 and pinflex.Options(reduce=0).reduce is not False
    assert pinflex.Options(reduce=3.0).reduce == 3


def test_cli_json_error_estimate_and_no_reduce() -> None:
    def run(*extra: str) -> dict:
        out = subprocess.run([sys.executable, "-m", "pinflex", "modes", "fivebar", "-n", "4",
                              "--json", *extra], capture_output=True, text=True, check=True)
        return json.loads(out.stdout)

    auto, full = run(), run("--no-reduce")
    assert len(auto["error_estimate"]) == 4 and all(e >= 0 for e in auto["error_estimate"])
    assert all("error_estimate" in m for m in auto["modes"])
    assert all(e == 0 for e in full["error_estimate"])
    assert full["dofs"] > auto["dofs"]
    err = np.abs(np.array(auto["frequencies_hz"]) / np.array(full["frequencies_hz"]) - 1)
    assert np.all(err <= np.array(auto["error_estimate"]) + 1e-12)
    proc = subprocess.run([sys.executable, "-m", "pinflex", "modes", "fivebar", "--reduce", "2",
                           "--no-reduce"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--no-reduce" in proc.stderr


def test_false_is_not_zero() -> None:
    """reduce=False (full mesh) and reduce=0 (Guyan) differ, whatever ran before."""
    assert pinflex.Options(reduce=False) != pinflex.Options(reduce=0)
    robot = pinflex.load("fivebar")
    full = pinflex.modes(robot, n=4, reduce=False)
    guyan = pinflex.modes(robot, n=4, reduce=0)
    assert guyan.dofs < full.dofs
    assert np.all(guyan.frequencies_hz >= full.frequencies_hz * (1 - 1e-12))  # Rayleigh-Ritz


def test_truncation_memo_shares_equal_links_family_with_the_same_numbers() -> None:
    """Equal links truncated with a memo (what every pose's first trial does) are the
    links truncated one by one, array for array, and share one truncated family
    (pinflex.core.families.truncate)."""
    from pinflex.core.families import family_size, truncate
    from pinflex.robot.structure import structure_at

    robot = pinflex.load("stewart")
    res = pinflex.modes(robot, n=6)
    s = structure_at(robot, res.q)
    reduced = [b for b in s.beams if family_size(b)]
    assert len(reduced) == 12 and len({id(b.reduction) for b in reduced}) == 1  # one family
    memo: dict[tuple[int, int], tuple[object, ...]] = {}
    for k in (3, 5):
        shared = [truncate(b, k, memo) for b in reduced]
        alone = [truncate(b, k) for b in reduced]
        for x, y in zip(shared, alone, strict=True):
            assert x.n_internal == y.n_internal == k
            for field in ("local_K", "local_M"):
                assert np.array_equal(getattr(x, field), getattr(y, field))
            assert x.reduction is not None and y.reduction is not None
            assert np.array_equal(x.reduction.omega2, y.reduction.omega2)
            assert np.array_equal(x.reduction.C, y.reduction.C)
            assert x.reduction.cut == y.reduction.cut
            assert np.array_equal(x.nodes, y.nodes)  # each link keeps its own placement
        assert len({id(b.reduction) for b in shared}) == 1


@pytest.mark.parametrize("elements", [None, 100])
def test_residual_model_is_the_galerkin_projection_on_its_vectors(elements: int | None
                                                                   ) -> None:
    """pinflex.core.families.residual_model's matrices, made from the family's spectrum,
    are the projection of the link's own mesh on [static modes, k modes, F_r B] built here
    from K_ii solves: the same free-free spectrum (to 1e-9; the two routes differ by
    round-off only). All 12 residual directions kept, so the subspace is not a choice.
    With 100 elements per link (594 interior DOFs, above DENSE_MAX) the family has only its
    first FAMILY_MAX modes, from a sparse solve: its vectors come from the sums over the
    whole spectrum and the modes' share of them (LinkReduction.tail, .static), and are the
    same projection to the round-off of that stiffer interior (below)."""
    import scipy.linalg as sla

    from pinflex.core.assembly import dense
    from pinflex.core.assembly.links import local_link_matrices
    from pinflex.core.families import (
        FAMILY_MAX,
        residual_directions,
        residual_model,
        with_residual,
    )
    from pinflex.options import Options
    from pinflex.robot.structure import structure_at

    robot = pinflex.load("fivebar")
    q = pinflex.solve_pose(robot).q
    meshed = {b.name: b for b in structure_at(robot, q, Options(reduce=False,
                                                                 elements=elements)).beams}
    for b in structure_at(robot, q, Options(elements=elements)).beams:
        if b.reduction is None:
            continue
        partial = b.reduction.static is not None  # the sparse family's data
        assert partial == (elements is not None)
        assert not partial or b.reduction.omega2.size == FAMILY_MAX
        K, M = (dense(A) for A in local_link_matrices(meshed[b.name]))  # CSR above 400
        ends = [int(np.argmin(np.linalg.norm(meshed[b.name].nodes - p, axis=1)))
                for p in b.nodes]
        bd = np.array([6 * i + d for i in ends for d in range(6)])
        it = np.setdiff1d(np.arange(K.shape[0]), bd)
        Kii, Mii = K[np.ix_(it, it)], M[np.ix_(it, it)]
        psi = -np.linalg.solve(Kii, K[np.ix_(it, bd)])
        w2, phi = sla.eigh(Kii, Mii)
        for k in (0, 2):
            assert residual_directions(b, k) == 12
            Bm = Mii @ psi + M[np.ix_(it, bd)]
            X = np.linalg.solve(Kii, Bm) - phi[:, :k] @ ((phi[:, :k].T @ Bm) / w2[:k, None])
            T = np.zeros((K.shape[0], 12 + k + 12))
            T[bd, np.arange(12)] = 1.0
            T[np.ix_(it, np.arange(12))] = psi
            T[np.ix_(it, 12 + np.arange(k + 12))] = np.hstack([phi[:, :k], X])
            ref = sla.eigh(T.T @ K @ T, T.T @ M @ T, eigvals_only=True)[6:]
            model = residual_model(b, k, 12)
            assert model is not None
            link = with_residual(b, model)
            assert link.n_internal == k + 12 and link.local_K is not None
            got = sla.eigh(link.local_K, link.local_M, eigvals_only=True)[6:]
            rel = np.abs(got / ref - 1)
            if partial:  # cond(K_ii) = 5e9: the two routes' K_ii solves differ by 3e-10
                # (measured), which the vectors' own (top) modes amplify: 3e-7 to 5e-7
                # there, 6e-9 to 3e-8 on the link's first 12 (k = 2, 0)
                assert rel[:12].max() <= 1e-7 and rel.max() <= 5e-6, rel
            else:
                assert rel.max() <= 1e-9, rel
            # the shapes on the link's mesh (what the viewer draws) are those coordinates'
            assert link.recovery is not None
            R = link.recovery[1]
            for A, Ar in ((K, link.local_K), (M, link.local_M)):
                err = np.abs(R.T @ A @ R - Ar).max() / np.abs(Ar).max()
                assert err <= (1e-7 if partial else 1e-9)  # measured 1.8e-8 and 2e-10


@pytest.mark.parametrize("name, elements", [("stewart", None), ("fivebar", None),
                                            ("3t1r", None), ("fivebar", 100)])
def test_residual_vectors_bound_holds_at_tight_tolerance(name: str, elements: int | None
                                                         ) -> None:
    """With tolerance=1e-6 the sizing keeps residual vectors (pinflex.core.autoreduce.Sizing)
    and every mode, at two poses, is within its stated bound of the full mesh as given;
    also with links meshed finely (100 elements: the sparse families' vectors, with the
    modes kept that the five-bar's band needs)."""
    from pinflex.analysis import reduction_sizing

    robot = pinflex.load(name)
    opts = pinflex.Options(tolerance=1e-6, elements=elements)
    sizing = reduction_sizing(robot, 8, opts)
    assert sizing is not None and sizing.residual  # type: ignore[attr-defined]
    assert elements is None or min(sizing.values()) > 0  # modes and vectors together
    values = [0.0, 0.01] if name == "stewart" else [0.0, 0.1]
    act = robot.actuated[0]
    for v in values:
        pose = {act: v}
        auto = pinflex.modes(robot, pose, n=8, options=opts)
        full = pinflex.modes(robot, pose, n=8, elements=elements, reduce=False)
        err = np.abs(auto.frequencies_hz / full.frequencies_hz - 1)
        assert np.all(err <= auto.error_estimate + 1e-12), (err, auto.error_estimate)
        assert np.all(auto.error_estimate <= 1e-6)
        assert auto.dofs < full.dofs


@pytest.mark.parametrize("name", ["2prrr", "3t1r"])
def test_auto_bound_holds_over_a_map_meshed_finer(name: str) -> None:
    """Over a 4 x 4 map (20 elements per link, 4 modes), every pose's frequencies are
    within the bound it states of the mesh's own: a scan of this kind found the 2-PRRR's
    full mesh (sparse) losing one mode of a close pair on 3 of these 16 poses (its 4th
    mode 1.1e-3 off, the bound 6.5e-6; fixed by core/solvers/sturm.py, 2026-12-25).
    Reference: the full mesh as given (2-PRRR, 480 DOFs) and, for the 3T1R, the mesh
    reduced with every fixed-interface mode of its links (114 per link: the mesh's
    eigenproblem exactly, on 1890 of its 1906 DOFs): the 3T1R's full-mesh solve carries
    round-off of 2e-8 to 6e-8 on its first mode, above that mode's bound (1e-8)."""
    robot = pinflex.load(name)
    grid = {a: np.linspace(-0.1, 0.1, 4) for a in list(robot.actuated)[:2]}
    auto = pinflex.map(robot, grid=grid, n=4, track=False, elements=20)
    ref = pinflex.map(robot, grid=grid, n=4, track=False, elements=20,
                      reduce=False if name == "2prrr" else 114)
    assert auto.ok.all() and ref.ok.all()
    err = np.abs(auto.frequencies_hz / ref.frequencies_hz - 1)
    assert np.all(err <= auto.error_estimate), float((err / auto.error_estimate).max())
