"""Independent OpenSeesPy models of the bundled ``fivebar`` (at any motor angles) and ``stewart``
robots.

Written from the mechanisms' parameters (``PARAMS`` / ``geometry()`` in each robot's
``make.py``), never from pinflex's internal structures, so that a test comparing the two
checks pinflex's joint and closure handling against a general-purpose FE code.

Modelling choices (OpenSees 3.7, 3-D, 6 DOF per node):

* Links: ``elasticBeamColumn`` with consistent mass (``-cMass``), ``n`` elements per link,
  local x-z plane through the link frame's z axis (as pinflex's beam convention). OpenSees'
  consistent mass already includes the torsional inertia rho*J per unit length (checked in
  tests/test_opensees.py::test_opensees_beam_includes_torsional_inertia); for circular
  tubes J = Iy + Iz, the polar moment pinflex uses, so no correction is needed.
* Revolutes with a global axis (the five-bar: all along z): coincident nodes and
  ``equalDOF`` on ux uy uz rx ry. Locked actuators: the node is fixed.
* Joints with non-global axes (Stewart): ``zeroLength`` elements with ``-orient`` along the
  joint, penalty springs (``penalty`` N/m, N m/rad) in the constrained directions, the real
  actuator spring along the prismatic axis. The U joint's translations are fixed exactly
  (``fix``); only its torsion about the leg axis is a penalty spring. The S joint (the
  '3d' closure) is a zeroLength with three translational penalty springs between the leg's
  top node and a platform node.
* Rigid bodies: a mass node at the centre of mass, ``rigidLink('beam', ...)`` to its
  attachment nodes.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

ROBOTS = Path(__file__).resolve().parents[1] / "robots"


def robot_params(name: str) -> ModuleType:
    """Import ``robots/<name>/make.py`` as a module (its ``PARAMS``, ``geometry()``...)."""
    path = ROBOTS / name / "make.py"
    modname = f"_pinflex_make_{name}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[modname] = mod
    spec.loader.exec_module(mod)
    return mod


def _tube(ro: float, ri: float) -> tuple[float, float, float]:
    A = math.pi * (ro**2 - ri**2)
    inertia = math.pi * (ro**4 - ri**4) / 4.0
    return A, inertia, 2.0 * inertia


class _Builder:
    """Small helper holding node/element counters."""

    def __init__(self, ops: ModuleType) -> None:
        self.ops = ops
        self.node_tag = 0
        self.ele_tag = 0
        self.transf_tag = 0
        self.mat_tag = 0

    def node(self, xyz) -> int:
        self.node_tag += 1
        self.ops.node(self.node_tag, *map(float, xyz))
        return self.node_tag

    def beam(self, x1, x2, n: int, A: float, E: float, G: float, J: float, Iy: float,
             Iz: float, rho: float, vecxz) -> list[int]:
        """Nodes (n+1) and n elements from x1 to x2; returns the node tags."""
        self.transf_tag += 1
        self.ops.geomTransf("Linear", self.transf_tag, *map(float, vecxz))
        x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
        tags = [self.node(x1 + (x2 - x1) * k / n) for k in range(n + 1)]
        for a, b in zip(tags[:-1], tags[1:], strict=True):
            self.ele_tag += 1
            self.ops.element("elasticBeamColumn", self.ele_tag, a, b, A, E, G, J, Iy, Iz,
                             self.transf_tag, "-mass", rho * A, "-cMass")
        return tags

    def spring_mat(self, k: float) -> int:
        self.mat_tag += 1
        self.ops.uniaxialMaterial("Elastic", self.mat_tag, float(k))
        return self.mat_tag

    def zero_length(self, a: int, b: int, springs: dict[int, float], x, yp) -> None:
        dirs = sorted(springs)
        mats = [self.spring_mat(springs[d]) for d in dirs]
        self.ele_tag += 1
        self.ops.element("zeroLength", self.ele_tag, a, b, "-mat", *mats, "-dir", *dirs,
                         "-orient", *map(float, x), *map(float, yp))


def _eigen(ops: ModuleType, n: int) -> np.ndarray:
    # The default (ARPACK, shift-and-invert) solver. '-fullGenLapack' reports spurious
    # zero eigenvalues on these constrained models (the infinite eigenvalues of the
    # massless, constrained directions come back as 0 from its QZ), so it is not used.
    # Its fastest correct system here (benchmarks/bench_speed.py times this side, so it
    # gets its best): ProfileSPD, measured against BandGen, BandSPD, UmfPack and
    # FullGeneral on both robots (1.8x faster than BandGen on the 6-UPS; SparseSYM
    # returned zero eigenvalues on these models).
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("ProfileSPD")
    w2 = np.array(ops.eigen(n))
    ops.wipe()
    return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * math.pi)


def fivebar_points(mot1: float = 0.0, mot2: float = 0.0) -> dict[str, tuple[float, ...]]:
    """The five-bar's points A1, A2, K1, K2, P [m] with its motors turned by ``mot1``,
    ``mot2`` [rad] (both about +z, as in its URDF), from its parameters alone: the elbows
    on the proximal links' circles, the tip where the distal links' circles meet, on the
    branch of the home pose (above the elbows)."""
    mk = robot_params("fivebar")
    p, g = mk.PARAMS, mk.geometry()
    if mot1 == 0.0 and mot2 == 0.0:
        return g
    l1, l2 = p["l_prox"], p["l_dist"]
    a1 = math.radians(p["prox_angle_deg"]) + mot1
    a2 = math.pi - math.radians(p["prox_angle_deg"]) + mot2
    A1, A2 = np.array(g["A1"]), np.array(g["A2"])
    K1 = A1 + l1 * np.array([math.cos(a1), math.sin(a1), 0.0])
    K2 = A2 + l1 * np.array([math.cos(a2), math.sin(a2), 0.0])
    half = 0.5 * (K2 - K1)
    d = float(np.linalg.norm(half))
    up = np.array([-half[1], half[0], 0.0]) / d  # normal to K1 K2, on the home side
    P = K1 + half + math.sqrt(l2 * l2 - d * d) * up
    return {"A1": g["A1"], "A2": g["A2"], "K1": tuple(K1), "K2": tuple(K2), "P": tuple(P)}


def fivebar_frequencies(n_modes: int = 10, elements: int = 8, mot1: float = 0.0,
                        mot2: float = 0.0) -> np.ndarray:
    """First natural frequencies [Hz] of robots/fivebar with its motors (locked) turned by
    ``mot1``, ``mot2`` [rad] from the home pose (:func:`fivebar_points`)."""
    import openseespy.opensees as ops

    mk = robot_params("fivebar")
    p, g = mk.PARAMS, fivebar_points(mot1, mot2)
    E, rho = p["E"], p["rho"]
    G = E / (2.0 * (1.0 + p["nu"]))
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    b = _Builder(ops)
    z = (0.0, 0.0, 1.0)
    Ap, Ip, Jp = _tube(p["prox_ro"], p["prox_ri"])
    Ad, Id, Jd = _tube(p["dist_ro"], p["dist_ri"])
    legs = []
    for A, K in ((g["A1"], g["K1"]), (g["A2"], g["K2"])):
        prox = b.beam(A, K, elements, Ap, E, G, Jp, Ip, Ip, rho, z)
        dist = b.beam(K, g["P"], elements, Ad, E, G, Jd, Id, Id, rho, z)
        ops.fix(prox[0], 1, 1, 1, 1, 1, 1)          # locked base motor
        ops.equalDOF(prox[-1], dist[0], 1, 2, 3, 4, 5)  # elbow revolute about z
        legs.append(dist)
    # tip: distal_2's end node carries the tool (centre of mass at P); revolute about z
    # to distal_1's end node.
    tip = legs[1][-1]
    ix, iy, iz = mk.tool_inertia(p)
    m = p["tool_mass"]
    ops.mass(tip, m, m, m, ix, iy, iz)
    ops.equalDOF(tip, legs[0][-1], 1, 2, 3, 4, 5)
    return _eigen(ops, n_modes)


def stewart_frequencies(n_modes: int = 10, elements: int = 8, penalty: float = 1e14,
                        k_act: float | None = None) -> np.ndarray:
    """First natural frequencies [Hz] of robots/stewart at its home pose.

    Args:
        n_modes: number of modes.
        elements: elements per leg tube (each leg has two tubes).
        penalty: stiffness of the penalty springs of the U, P and S joints [N/m, N m/rad].
        k_act: actuator stiffness [N/m] (default: PARAMS["k_act"]).
    """
    import openseespy.opensees as ops

    mk = robot_params("stewart")
    p, g = mk.PARAMS, mk.geometry()
    E, rho = p["E"], p["rho"]
    G = E / (2.0 * (1.0 + p["nu"]))
    A, inertia, J = _tube(p["ro"], p["ri"])
    ka = p["k_act"] if k_act is None else k_act
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    b = _Builder(ops)
    C = b.node(g["C"])
    ix, iy, iz = mk.platform_inertia(p)
    m = p["plat_mass"]
    ops.mass(C, m, m, m, ix, iy, iz)
    for leg in g["legs"]:
        d, y, zl = leg["R"]
        lower = b.beam(leg["B"], leg["Q"], elements, A, E, G, J, inertia, inertia, rho, zl)
        upper = b.beam(leg["Q"], leg["P"], elements, A, E, G, J, inertia, inertia, rho, zl)
        # U joint at B: translations fixed; rotation about the leg axis blocked (penalty)
        gnd = b.node(leg["B"])
        ops.fix(gnd, 1, 1, 1, 1, 1, 1)
        ops.fix(lower[0], 1, 1, 1, 0, 0, 0)
        b.zero_length(gnd, lower[0], {4: penalty}, d, y)
        # P joint at Q: actuator spring along d, everything else tied (penalty)
        b.zero_length(lower[-1], upper[0], {1: ka, 2: penalty, 3: penalty, 4: penalty,
                                            5: penalty, 6: penalty}, d, y)
        # S joint at P: translations tied to a platform node (penalty), rotations free
        pn = b.node(leg["P"])
        ops.rigidLink("beam", C, pn)
        b.zero_length(pn, upper[-1], {1: penalty, 2: penalty, 3: penalty},
                      (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    return _eigen(ops, n_modes)
