"""pinflex against independent OpenSeesPy models of the bundled fivebar and stewart
(tests/opensees_models.py): same mesh (8 elements per link), first 10 modes within 0.5 %.
Neither robot has a mechanism mode at its home pose (pinflex reports 0; OpenSees' model
has no zero-stiffness motion), so all computed modes are compared.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import require  # noqa: E402

ops = require("openseespy.opensees", module_level=True)

import opensees_models as om  # noqa: E402

import pinflex  # noqa: E402

N_MODES = 10
ELEMENTS = 8


def _pinflex(name: str) -> np.ndarray:
    # the same mesh as the OpenSees model (reduce=False: not the default automatic reduction)
    res = pinflex.modes(pinflex.load(om.ROBOTS / name), n=N_MODES, elements=ELEMENTS,
                        reduce=False)
    assert len(res.mechanisms) == 0
    return res.frequencies_hz


def test_opensees_beam_includes_torsional_inertia():
    """OpenSees 3.7's elasticBeamColumn consistent mass carries rho*J of torsional inertia:
    a fixed-free shaft's first torsion mode matches pinflex's (rho*(Iy+Iz), = rho*J for a
    tube) to 1e-6, without extra nodal rotational mass."""
    from conftest import direction_energy, straight_beam

    from pinflex.core.assembly import assemble
    from pinflex.core.sections import Material, tube
    from pinflex.core.solvers.modal import solve

    mat = Material.make(E=2.1e11, rho=7800.0, nu=0.3)
    sec = tube(0.03, 0.025)
    a = assemble(straight_beam(sec, mat, 1.0, 8))
    e = solve(a.K, a.M, 12, a.mechanisms)
    f_pf = e.frequencies_hz[direction_energy(a, e.shapes)[:, 3] > 0.9][0]

    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    for i in range(9):
        ops.node(i + 1, i / 8, 0.0, 0.0)
    ops.fix(1, 1, 1, 1, 1, 1, 1)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    for i in range(8):
        ops.element("elasticBeamColumn", i + 1, i + 1, i + 2, sec.A, mat.E, mat.G, sec.J,
                    sec.Iy, sec.Iz, 1, "-mass", mat.rho * sec.A, "-cMass")
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGen")
    f_os = np.sqrt(np.array(ops.eigen(12))) / (2 * math.pi)
    ops.wipe()
    assert f_pf == pytest.approx(math.sqrt(mat.G / mat.rho) / 4.0, rel=2e-3)  # 8 linear el.
    assert np.min(np.abs(f_os / f_pf - 1)) < 1e-6


def test_fivebar_matches_opensees():
    f_os = om.fivebar_frequencies(N_MODES, ELEMENTS)
    f_pf = _pinflex("fivebar")
    # measured: max relative difference 1.1e-9 (revolutes as exact equalDOF)
    np.testing.assert_allclose(f_pf, f_os, rtol=5e-3)
    np.testing.assert_allclose(f_pf, f_os, rtol=1e-6)


@pytest.mark.parametrize("mot1, mot2, elements", [(0.15, 0.05, ELEMENTS), (-0.1, 0.12, ELEMENTS),
                                                  (0.12, -0.15, ELEMENTS), (0.15, 0.05, 20),
                                                  (-0.8, 0.4, ELEMENTS)])
def test_fivebar_matches_opensees_away_from_home(mot1: float, mot2: float,
                                                 elements: int) -> None:
    """The five-bar with its motors turned: the OpenSees model's geometry from the
    mechanism's parameters and circle intersections (tests/opensees_models.py:
    fivebar_points), pinflex's from Pinocchio and its closure Newton. The same mesh
    agrees as at home (measured: 8.4e-10 at each of these poses, whose frequencies are
    5-15 % from home's; 8.6e-10 with 20 elements per link, whose 477 DOFs pinflex solves
    sparse); the default (reduced) answer is within the bound it states, plus that
    agreement. At (-0.8, 0.4) pinflex closed the loop on the other branch (tip below the
    elbows; its first frequency 36 % off) before pinflex.robot.branch."""
    f_os = om.fivebar_frequencies(N_MODES, elements, mot1, mot2)
    robot = pinflex.load(om.ROBOTS / "fivebar")
    pose = {"mot1": mot1, "mot2": mot2}
    full = pinflex.modes(robot, pose, n=N_MODES, elements=elements, reduce=False)
    np.testing.assert_allclose(full.frequencies_hz, f_os, rtol=1e-6)
    assert not np.allclose(f_os, om.fivebar_frequencies(N_MODES, elements), rtol=1e-3)
    auto = pinflex.modes(robot, pose, n=N_MODES, elements=elements)
    assert np.all(np.abs(auto.frequencies_hz / f_os - 1) <= auto.error_estimate + 1e-6)


def test_stewart_matches_opensees():
    f_os = om.stewart_frequencies(N_MODES, ELEMENTS, penalty=1e14)
    f_pf = _pinflex("stewart")
    # measured: max relative difference 9e-8 (U, P, S joints as penalty zeroLength springs)
    np.testing.assert_allclose(f_pf, f_os, rtol=5e-3)
    np.testing.assert_allclose(f_pf, f_os, rtol=1e-5)


def test_stewart_penalty_does_not_bias_the_reference():
    """Penalty 1e13 vs 1e14 N/m (2e3 and 2e4 times the stiffest element, EA/h = 5e9):
    the frequencies move by less than 0.05 % (measured 8e-7)."""
    f13 = om.stewart_frequencies(N_MODES, ELEMENTS, penalty=1e13)
    f14 = om.stewart_frequencies(N_MODES, ELEMENTS, penalty=1e14)
    assert np.max(np.abs(f13 / f14 - 1)) < 5e-4


def test_stewart_actuator_stiffness_is_the_same_spring():
    """Both models with stiffer actuators (2e8 N/m): frequencies rise the same way."""
    k = 2e8
    f_os = om.stewart_frequencies(N_MODES, ELEMENTS, penalty=1e14, k_act=k)
    robot = pinflex.load(om.ROBOTS / "stewart")
    res = pinflex.modes(robot, n=N_MODES, elements=ELEMENTS, reduce=False,
                        stiffness={f"mot_{i}": k for i in range(1, 7)})
    np.testing.assert_allclose(res.frequencies_hz, f_os, rtol=1e-5)
    assert res.frequencies_hz[0] > _pinflex("stewart")[0] * 1.5
