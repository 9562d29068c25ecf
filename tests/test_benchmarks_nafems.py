"""Published benchmark frequencies (/work/shared/reference/benchmarks.md), core API.

Tolerances follow what each source publishes: 0.5 % (or tighter, as measured) where the
reference is given to 4-5 digits; each test names its source and element count.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import direction_energy, fixed_joint, point_mass

from pinflex.core import joints as J  # noqa: N812
from pinflex.core.assembly import assemble
from pinflex.core.inertia import Inertia
from pinflex.core.sections import Material, circle, explicit, rectangle, tube
from pinflex.core.solvers.modal import solve
from pinflex.core.structure import GROUND, Attachment, Beam, Closure, Joint, RigidBody, Structure

Z = np.array([0.0, 0.0, 1.0])


def _solve(s, n):
    a = assemble(s)
    e = solve(a.K, a.M, n, a.mechanisms)
    return a, e


# ---------------------------------------------------------------------------------------
# NAFEMS FV2 (R0015, TNSB Rev. 3; Altair OptiStruct OS-V:0400): pin-ended double cross.
def fv2_structure(n_el: int = 4) -> Structure:
    mat = Material.make(E=200e9, rho=8000.0, nu=0.3)
    sec = rectangle(0.125, 0.125)  # I = 2.0345e-5 m^4
    beams, joints, closures = [], [], []
    for k in range(8):
        ang = math.radians(45 * k)
        tip = 5.0 * np.array([math.cos(ang), math.sin(ang), 0.0])
        s = np.linspace(0.0, 1.0, n_el + 1)
        nodes = tip[None, :] * (1.0 - s[:, None])  # from the pinned tip to the centre
        name = f"arm{k}"
        beams.append(Beam(name, nodes, sec, mat, "euler", Z))
        # pinned tip, out-of-plane restrained: a revolute about z to the ground
        joints.append(Joint(f"pin{k}", Attachment(GROUND, tip), Attachment(name, tip),
                            J.revolute(Z), np.zeros(1), "R"))
        if k:  # rigid connection of the arms at the free centre node
            closures.append(Closure(f"centre{k}", Attachment(name, np.zeros(3)),
                                    Attachment("arm0", np.zeros(3)), "6d"))
    return Structure(tuple(beams), (), tuple(joints), tuple(closures))


@pytest.mark.parametrize("n_el, rtol", [(4, 7e-3), (16, 6e-3)])
def test_nafems_fv2_double_cross_in_plane(n_el, rtol):
    a, e = _solve(fv2_structure(n_el), 60)
    frac = direction_energy(a, e.shapes)
    in_plane = frac[:, [0, 1, 5]].sum(axis=1) > 0.99
    f = e.frequencies_hz[in_plane][:16]
    ref = np.array([11.336] + [17.709] * 7 + [45.345] + [57.390] * 7)
    # 4 elements per arm as in the benchmark: measured max deviation 0.62 % (modes 12-16,
    # 57.748). Converged (16 elements): modes 2-8 and 12-16 -> 17.709 and 57.391 (0.00 %),
    # but the double modes 2-3 and 10-11, in which the centre translates and the arms
    # stretch, converge to 17.681 (-0.16 %) and 57.076 (-0.55 %): the published values
    # coincide with those of the other modes, as for inextensible arms.
    np.testing.assert_allclose(f, ref, rtol=rtol)
    np.testing.assert_allclose(f[[0, 3, 4, 5, 6, 7, 8]], ref[[0, 3, 4, 5, 6, 7, 8]],
                               rtol=rtol if n_el == 4 else 2e-4)


# ---------------------------------------------------------------------------------------
# VPCS SDLL15 case 1 (sheet SDLL15/89, code_aster sdll15a): tube cantilever + tip mass.
def test_vpcs_sdll15_tube_cantilever_with_tip_mass():
    mat = Material.make(E=2.1e11, rho=7800.0, nu=0.3)
    sec = tube(0.175, 0.16)
    n = 20
    nodes = np.stack([np.linspace(0, 10, n + 1), np.zeros(n + 1), np.zeros(n + 1)], 1)
    b = Beam("tube", nodes, sec, mat, "euler", Z)
    end = nodes[-1]
    s = Structure((b,), (point_mass("tip", end, 1000.0),),
                  (fixed_joint("clamp", GROUND, "tube", np.zeros(3)),
                   fixed_joint("weld", "tube", "tip", end)))
    _, e = _solve(s, 10)
    ref = [1.65, 1.65, 16.07, 16.07, 50.02, 50.02, 76.47, 80.47, 103.2, 103.2]
    # published to 3-4 digits; 20 elements; measured max deviation 0.19 % (1.65 -> 1.6532)
    np.testing.assert_allclose(e.frequencies_hz, ref, rtol=5e-3)


# ---------------------------------------------------------------------------------------
# VPCS SDLL01 case 1 (code_aster sdll01a): short beam, simply supported, in-plane.
SDLL01_T = [431.555, 1265.924, 1498.295, 2870.661, 3797.773, 4377.837]


def sdll01_structure(theory: str, n: int = 40) -> Structure:
    mat = Material.make(E=2e11, rho=7800.0, nu=0.3)
    k = 1.0 / 1.17692  # shear-area factor (shear coefficient 1.17692)
    sec = explicit(0.02, 1.6667e-5, 6.6667e-5, 4.5776e-5, ky=k, kz=k)
    Lb = 1.0
    nodes = np.stack([np.linspace(0, Lb, n + 1), np.zeros(n + 1), np.zeros(n + 1)], 1)
    b = Beam("beam", nodes, sec, mat, theory, Z)
    o, end = np.zeros(3), nodes[-1].copy()
    x = np.array([1.0, 0.0, 0.0])
    # pin at x = 0 (revolute about z); roller at x = L: a massless carriage sliding along x
    # with a revolute about z, welded to the beam end.
    joints = (
        Joint("pin", Attachment(GROUND, o), Attachment("beam", o), J.revolute(Z), np.zeros(1)),
        Joint("slide", Attachment(GROUND, end), Attachment("carriage", end), J.prismatic(x),
              np.zeros(1), "P"),
        Joint("hinge", Attachment("carriage", end), Attachment("hub", end), J.revolute(Z),
              np.zeros(1)),
    )
    rigid = (RigidBody("carriage", end), RigidBody("hub", end))
    closures = (Closure("roller", Attachment("hub", end), Attachment("beam", end), "6d"),)
    return Structure((b,), rigid, joints, closures)


def _in_plane(s, n_modes=40):
    a, e = _solve(s, n_modes)
    frac = direction_energy(a, e.shapes)
    return e.frequencies_hz[frac[:, [0, 1, 5]].sum(axis=1) > 0.99]


def timoshenko_ss(n: int) -> float:
    """Closed form of benchmarks.md for the simply supported Timoshenko beam, mode n [Hz]."""
    E, nu, rho = 2e11, 0.3, 7800.0
    G = E / (2 * (1 + nu))
    A, I, k = 0.02, 6.6667e-5, 1.0 / 1.17692
    al = n * math.pi / 1.0
    a2 = rho**2 * I / (k * G)
    a1 = -(rho * A + rho * I * al**2 + E * I * al**2 * rho / (k * G))
    a0 = E * I * al**4
    w2 = (-a1 - math.sqrt(a1 * a1 - 4 * a2 * a0)) / (2 * a2)
    return math.sqrt(w2) / (2 * math.pi)


def test_vpcs_sdll01_timoshenko():
    f = _in_plane(sdll01_structure("timoshenko"))[:6]
    # code_aster's analytical reference; 40 elements: measured deviations +0.08 % (431.89),
    # +0.01 %, +0.16 % (1500.77), +0.10 %, +0.06 %, -0.16 % (4370.8)
    np.testing.assert_allclose(f, SDLL01_T, rtol=5e-3)
    # the closed form of benchmarks.md (431.883, 1500.370, 2870.801) is what the element
    # converges to (80 elements: 431.885, 1500.469); the published 431.555 / 1498.295 sit
    # 0.08 % / 0.14 % below that formula
    np.testing.assert_allclose(f[[0, 2, 3]], [timoshenko_ss(n) for n in (1, 2, 3)], rtol=1.5e-3)


def test_vpcs_sdll01_euler_separates_the_theories():
    f = _in_plane(sdll01_structure("euler"))
    bending = [x for x in f if abs(x - 1265.924) > 5 and abs(x - 3797.773) > 5][:2]
    np.testing.assert_allclose(bending, [459.2, 1836.9], rtol=1e-3)
    assert bending[0] / SDLL01_T[0] - 1 > 0.06  # Euler overestimates by 6.4 %


# ---------------------------------------------------------------------------------------
# NAFEMS FV4 as in Altair OptiStruct OS-V:0410; geometry inferred in benchmarks.md
# (L = 10 m, solid circle d = 0.5 m, masses at +2 m / -2 m on one transverse axis).
def test_nafems_fv4_cantilever_with_offset_masses():
    mat = Material.make(E=200e9, rho=8000.0, nu=0.3)
    n = 5
    nodes = np.stack([np.linspace(0, 10, n + 1), np.zeros(n + 1), np.zeros(n + 1)], 1)
    b = Beam("beam", nodes, circle(0.25), mat, "euler", Z)
    end = nodes[-1].copy()
    y = np.array([0.0, 2.0, 0.0])
    masses = RigidBody("masses", end, (Inertia("m1", 10000.0, end + y, np.zeros((3, 3))),
                                       Inertia("m2", 1000.0, end - y, np.zeros((3, 3)))))
    s = Structure((b,), (masses,), (fixed_joint("clamp", GROUND, "beam", np.zeros(3)),
                                    fixed_joint("links", "beam", "masses", end)))
    _, e = _solve(s, 6)
    ref = [1.723, 1.727, 7.413, 9.972, 18.155, 26.957]
    # 5 elements as in the source; the inferred geometry reproduces within 0.15 %
    np.testing.assert_allclose(e.frequencies_hz, ref, rtol=3e-3)
