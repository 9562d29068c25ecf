"""Invariants of the assembled models of the bundled fivebar and stewart robots, and of the
Gepetto 5-bar (its 654-tonne marker spheres and coaxial revolutes at the tip)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import ROBOTS, THIRD_PARTY, require

import pinflex
from pinflex.core.assembly import dense

MINE = {"fivebar": "ground", "stewart": "base"}  # robot -> root link


@pytest.fixture(scope="module", params=sorted(MINE))
def robot_name(request):
    return request.param


def test_matrices_symmetric_k_psd_m_pd(robot_name):
    for pose in ("home", None):
        a = pinflex.modes(pinflex.load(ROBOTS / robot_name), pose=pose, n=4).assembly
        K, M = dense(a.K), dense(a.M)
        assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
        assert np.abs(M - M.T).max() <= 1e-12 * np.abs(M).max()
        wk = np.linalg.eigvalsh(K)
        assert wk.min() > -1e-10 * wk.max()
        # no zero-stiffness motion at all: K is positive definite in q
        assert len(a.mechanisms.T) == 0 and wk.min() > 0
        wm = np.linalg.eigvalsh(M)
        assert wm.min() > 0.0


def tilted_copy(name: str, root: str, dest, rpy=(0.3, -0.5, 0.8), xyz=(0.1, -0.2, 0.3)):
    src = ROBOTS / name
    dest.mkdir()
    for f in ("robot.yaml", "flex.toml"):
        shutil.copy(src / f, dest / f)
    text = (src / "robot.urdf").read_text()
    head, tail = text.split(f'  <link name="{root}"', 1)
    extra = ('  <link name="world"/>\n'
             f'  <joint name="world_to_{root}" type="fixed">\n'
             f'    <parent link="world"/>\n    <child link="{root}"/>\n'
             f'    <origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>\n'
             '  </joint>\n')
    (dest / "robot.urdf").write_text(head + extra + f'  <link name="{root}"' + tail)
    return dest


@pytest.mark.parametrize("pose", ["home", "offset_or_tilted"])
def test_frequencies_unchanged_when_the_robot_is_tilted(robot_name, tmp_path, pose):
    pose = {"fivebar": {"home": "home", "offset_or_tilted": "offset"},
            "stewart": {"home": "home", "offset_or_tilted": "tilted"}}[robot_name][pose]
    # The mesh as given (reduce=False): the model itself is frame-invariant to 1e-8.
    ref = pinflex.modes(pinflex.load(ROBOTS / robot_name), pose=pose, n=10, reduce=False)
    d = tilted_copy(robot_name, MINE[robot_name], tmp_path / robot_name)
    rot = pinflex.modes(pinflex.load(d), pose=pose, n=10, reduce=False)
    np.testing.assert_allclose(rot.frequencies_hz, ref.frequencies_hz, rtol=1e-8)
    assert len(rot.mechanisms) == len(ref.mechanisms)
    # The automatic reduction chooses modes per link by a threshold, which round-off of
    # the placement may tip: the tilted answer stays within both stated bounds.
    ra = pinflex.modes(pinflex.load(ROBOTS / robot_name), pose=pose, n=10)
    rb = pinflex.modes(pinflex.load(d), pose=pose, n=10)
    assert np.all(np.abs(rb.frequencies_hz / ra.frequencies_hz - 1)
                  <= ra.error_estimate + rb.error_estimate + 1e-8)


def test_fivebar_converges_under_refinement():
    robot = pinflex.load(ROBOTS / "fivebar")
    # The mesh as given (reduce=False): the discretisation converges, not the reduction's
    # own error (within its bound, up to 5e-5 by default) on top of it.
    # Reference 16 elements: finer meshes hit a round-off floor of ~1e-7 (K/M condition),
    # e.g. mode 1 is 8.7e-8, 2.8e-7, 6.2e-8 off the 128-element value with 16, 32, 64.
    ref = pinflex.modes(robot, n=6, elements=16, reduce=False).frequencies_hz
    errs = np.array([np.abs(pinflex.modes(robot, n=6, elements=n, reduce=False).frequencies_hz
                            / ref - 1) for n in (1, 2, 4)])
    assert np.all(np.diff(errs, axis=0) < 0), errs
    # measured 2 -> 4 elements: error ratios 19, 11, 7.4, 16, 16, 15 (bending h^4, the
    # axial part of the modes h^2)
    assert np.all(errs[1] / errs[2] > 5), errs
    assert errs[2].max() < 2e-4


def test_condensed_is_never_below_exact(robot_name):
    robot = pinflex.load(ROBOTS / robot_name)
    # on the same (full) mesh: condensation is a Rayleigh-Ritz restriction of it
    ex = pinflex.modes(robot, n=10, formulation="exact", reduce=False).frequencies_hz
    co = pinflex.modes(robot, n=10, formulation="condensed", reduce=False).frequencies_hz
    assert np.all(co >= ex * (1 - 1e-9)), (co, ex)


GEPETTO_FLEX = {
    "materials": {"steel": {"E": 210e9, "nu": 0.3, "rho": 7800.0}},
    "defaults": {"material": "steel", "beam": "euler", "elements": 4},
    "links": {
        "rod": {"section": {"shape": "rectangle", "width": 0.05, "height": 0.02}},
        "rod_2": {"section": {"shape": "rectangle", "width": 0.05, "height": 0.02}},
        "rod_3": {"section": {"shape": "rectangle", "width": 0.05, "height": 0.02}},
        "end_rod": {"section": {"shape": "rectangle", "width": 0.05, "height": 0.02},
                    "ends": ["end_rod", "closedloop1_B"]},
    },
}


def test_gepetto_5bar_marker_spheres_spin_as_one_mechanism():
    """In 5bar_linkage the loop is closed by welding two 654-tonne spheres (inertia 163.6
    kg m^2), each on a revolute about the same axis at the tip: the weld leaves one
    zero-stiffness motion, the spheres turning together on the two coaxial revolutes. It
    carries mass (the spheres' inertia), so it is a mechanism, reported apart; the 1.3e6 kg
    that translates with the tip makes the elastic modes very low."""
    require(THIRD_PARTY)  # skipped without ../shared; with CI=true: fails
    robot = pinflex.load(THIRD_PARTY / "5bar_linkage", flex=GEPETTO_FLEX)
    for form in ("exact", "condensed"):
        res = pinflex.modes(robot, n=10, formulation=form)
        assert len(res.mechanisms) == 1
        m = res.mechanisms[0]
        assert set(m.joints) == {"closedloop1_A", "closedloop1_B"}
        assert set(m.bodies) == {"sphere", "sphere_2"}
        f = res.frequencies_hz
        assert np.all(np.isfinite(f)) and np.all(np.diff(f) >= 0)
        # REGRESSION CHECK (pinflex's own output, not validation): measured 0.0333, 0.209,
        # 0.606, 1.270, 2.176, then 122.9 Hz; the band only says "very low, then a gap"
        assert 0.02 < f[0] < 0.05 and f[4] < 3.0 < 100.0 < f[5]
    # the mechanism motion has no strain: K times it vanishes
    a = res.assembly
    v = a.mechanisms[:, 0]
    assert np.linalg.norm(a.K @ v) <= 1e-8 * abs(a.K).max() * np.linalg.norm(v)
    assert v @ (a.M @ v) > 0  # and it carries mass (the spheres spin)


@pytest.mark.parametrize("options", [{}, {"reduce": 2}, {"formulation": "condensed"},
                                     {"reduce": False}], ids=["auto", "reduce2", "condensed",
                                                              "full"])
def test_assembled_matrices_are_exactly_symmetric(options):
    """What lets the pipeline's eigensolves skip the symmetry check (check_symmetric=False):
    every bundled robot's K and M equal their transposes bit for bit, with the automatic
    reduction, reduce=2, the condensed formulation and the full mesh, and the solve gives
    the same numbers either way; its shapes are mass-normalised (V^T M V = I)."""
    from pinflex.core.solvers.modal import solve
    from pinflex.robot.bundled import bundled_robots

    for name in bundled_robots():
        a = pinflex.modes(pinflex.load(name), n=4, **options).assembly
        K, M = dense(a.K), dense(a.M)
        assert np.array_equal(K, K.T) and np.array_equal(M, M.T), name
        checked = solve(a.K, a.M, 4, a.mechanisms)
        trusted = solve(a.K, a.M, 4, a.mechanisms, check_symmetric=False)
        assert np.array_equal(checked.omega2, trusted.omega2), name
        assert np.array_equal(checked.shapes, trusted.shapes), name
        # mass-normalised by the eigenvalues (modal._pairs), not by a product with M: to
        # round-off (measured at 8 modes: diagonal within 2.7e-13, the condensed 2-PRRR;
        # off-diagonal 1.2e-13, as before)
        G = trusted.shapes.T @ M @ trusted.shapes
        assert np.abs(G - np.eye(G.shape[0])).max() <= 1e-12, name


@pytest.mark.parametrize("name, first, pose", [
    ("fivebar", {"mot1": -0.15, "mot2": -0.15}, {"mot1": 0.1, "mot2": 0.03}),
    ("3t1r", {"mot1": 0.05}, {"mot2": -0.05}),
    ("stewart", {"mot_1": 0.01}, {"mot_2": -0.015, "mot_4": 0.01}),
])
def test_a_poses_answer_does_not_depend_on_the_poses_analysed_before(name, first, pose):
    """The same bits on a new Robot and on one that analysed another pose first (or the
    default pose). What a Robot finds once from its geometry (the links' beams in their
    frames, the compound joints) is found at its neutral configuration; found at the first
    pose asked, it carried that pose's rounding: measured before, the frequencies differed
    by up to 1.2e-14 (five-bar), 3.8e-15 (6-UPS) and 6.8e-11 (3T1R)."""
    alone = pinflex.modes(pinflex.load(name), pose, n=6)
    for before in (first, None):
        robot = pinflex.load(name)
        pinflex.modes(robot, before, n=6)
        again = pinflex.modes(robot, pose, n=6)
        np.testing.assert_array_equal(again.frequencies_hz, alone.frequencies_hz)
        np.testing.assert_array_equal(again.shapes, alone.shapes)
        np.testing.assert_array_equal(again.error_estimate, alone.error_estimate)
