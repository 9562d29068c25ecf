"""pinflex.core.solvers.statics against OpenSeesPy static analyses (issue 5, item 1).

Reference numbers: tests/opensees_static.py builds independent OpenSees models of the
bundled fivebar and stewart from robots/<name>/make.py (PARAMS, geometry()) and the
actuator values of robots/<name>/flex.toml, same mesh (8 elements per link), and applies in
turn a unit force along and a unit moment about each of the frame's axes at the frame's
origin; the frame node's six displacements, rotated into the frame's axes, are the
compliance columns. pinflex is run with ``elements=8``.

Tolerance: 0.5 % of the largest |entry| of each block (translation-translation,
translation-rotation, rotation-translation, rotation-rotation); tiny cross terms are noise.
All frames tested have a finite compliance (no zero-stiffness motion of the frame: the
five-bar's motors are locked, the Stewart's actuators are 2e7 N/m springs).

Frame axes: the five-bar's ``distal_2`` frame (x along the link, ~50 deg from world x), the
tool frame at the ``offset`` pose (turned by 5.6 deg about z) and the Stewart's ``top_1``
frame (the leg frame, no axis near a world axis) are not world-aligned; each test also
checks that ignoring the rotation would break the tolerance, so a rotation bug would show.
"""

from __future__ import annotations

import sys

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from conftest import require  # noqa: E402

ops = require("openseespy.opensees", module_level=True)

import opensees_static as oss  # noqa: E402
from opensees_models import ROBOTS  # noqa: E402

import pinflex  # noqa: E402

ELEMENTS = 8
TOL = 5e-3
BLOCKS = {"tt": (slice(0, 3), slice(0, 3)), "tr": (slice(0, 3), slice(3, 6)),
          "rt": (slice(3, 6), slice(0, 3)), "rr": (slice(3, 6), slice(3, 6))}
# a wrench with every component, in the frame's axes [N, N m]
WRENCH = np.array([120.0, -80.0, 50.0, 7.0, -4.0, 9.0])


def _pose(robot: str, name: str) -> dict[str, float]:
    with open(ROBOTS / robot / "flex.toml", "rb") as fh:
        return tomllib.load(fh)["poses"][name]


def _stewart_strokes(name: str) -> np.ndarray:
    p = _pose("stewart", name)
    return np.array([p[f"mot_{i}"] for i in range(1, 7)])


def _block_dev(A: np.ndarray, B: np.ndarray) -> dict[str, float]:
    """Max |A - B| of each 3x3 block relative to the block's max |B|."""
    return {k: float(np.abs(A[r, c] - B[r, c]).max() / np.abs(B[r, c]).max())
            for k, (r, c) in BLOCKS.items()}


def _world(C: np.ndarray, R: np.ndarray) -> np.ndarray:
    """A frame-axes compliance expressed in world axes."""
    R6 = np.kron(np.eye(2), R)
    return R6 @ C @ R6.T


def _placement(robot, st, frame: str) -> tuple[np.ndarray, np.ndarray]:
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, st.q)
    M = data.oMf[robot.frame_id(frame, "test")]
    return M.translation, M.rotation


def _check(robot_name: str, frame_name: str, pose, build, *args, rotated: bool, **kwargs):
    """pinflex (fresh Robot) vs OpenSees: frame placement, compliance, deflection.

    ``build(*args, **kwargs)`` is the OpenSees builder of tests/opensees_static.py.
    """
    robot = pinflex.load(ROBOTS / robot_name)
    st = pinflex.stiffness(robot, frame_name, pose=pose, elements=ELEMENTS)
    assert np.all(np.isfinite(st.compliance))
    assert st.free_directions.shape[1] == 0
    # same configuration: pinflex's closed pose vs the independent closure/FK
    origin, R = oss.frame_placement(build, *args, **kwargs)
    t, Rp = _placement(robot, st, frame_name)
    np.testing.assert_allclose(t, origin, atol=1e-9)
    np.testing.assert_allclose(Rp, R, atol=1e-9)

    C_os = oss.compliance(build, *args, **kwargs)
    dev = _block_dev(st.compliance, C_os)
    assert max(dev.values()) < TOL, dev
    if rotated:  # the frame's axes matter: the world-axes matrix is far off
        assert max(_block_dev(_world(st.compliance, R), C_os).values()) > 5 * TOL
    # deflection under a combined wrench (frame axes) against an OpenSees static run
    u_os = oss.deflection(build, WRENCH, *args, **kwargs)
    u = st.deflection(WRENCH)
    for part in (slice(0, 3), slice(3, 6)):
        assert np.abs(u[part] - u_os[part]).max() < TOL * np.abs(u_os[part]).max()
    return st


def test_fivebar_tool_home():
    """fivebar, frame ``tool`` (P, world-aligned), home pose, motors locked."""
    _check("fivebar", "tool", None, oss.build_fivebar, 0.0, 0.0, ELEMENTS, rotated=False)


def test_fivebar_distal_2_home_non_world_axes():
    """fivebar, frame ``distal_2`` (elbow K2, axes turned ~50 deg about z), home pose."""
    _check("fivebar", "distal_2", None, oss.build_fivebar, 0.0, 0.0, ELEMENTS,
           frame="distal_2", rotated=True)


def test_fivebar_tool_offset_pose():
    """fivebar, frame ``tool`` at the flex.toml pose ``offset`` (mot1 0.15, mot2 0.05 rad):
    P from the intersection of the distal circles, tool axes turned 5.6 deg about z."""
    p = _pose("fivebar", "offset")
    _check("fivebar", "tool", "offset", oss.build_fivebar, p["mot1"], p["mot2"], ELEMENTS,
           rotated=True)


def test_stewart_platform_home():
    """stewart, frame ``platform`` (centre, world-aligned), home, actuators 2e7 N/m."""
    _check("stewart", "platform", None, oss.build_stewart, None, ELEMENTS, rotated=False)


def test_stewart_leg_top_frame_home_non_world_axes():
    """stewart, frame ``top_1`` (end of leg 1's upper tube, the leg frame's axes), home."""
    _check("stewart", "top_1", None, oss.build_stewart, None, ELEMENTS, frame="top_1",
           rotated=True)


# At a pose with unequal strokes the legs' axial compliance is that of two fixed-length
# tubes plus the actuator spring (OpenSees and the analytic truss sum_i k_i J_i^T J_i with
# 1/k_i = 1/k_act + L_i/(E A) agree to 2e-7). This caught a pinflex bug, now fixed: the
# lower tube was meshed up to the prismatic joint's child-side point, L/2 + q long.
def test_stewart_platform_tilted_pose():
    """stewart, frame ``platform`` at the flex.toml pose ``tilted`` (unequal strokes):
    platform pose from the six leg lengths (forward kinematics), tilted and turned axes."""
    _check("stewart", "platform", "tilted", oss.build_stewart, _stewart_strokes("tilted"),
           ELEMENTS, rotated=True)


def test_stewart_stiffness_does_not_depend_on_call_history():
    """The same robot object, 'tilted' computed first vs after 'home' (pinflex only)."""
    fresh = pinflex.stiffness(pinflex.load(ROBOTS / "stewart"), "platform", pose="tilted",
                              elements=ELEMENTS)
    robot = pinflex.load(ROBOTS / "stewart")
    pinflex.stiffness(robot, "platform", pose="home", elements=ELEMENTS)
    after = pinflex.stiffness(robot, "platform", pose="tilted", elements=ELEMENTS)
    assert max(_block_dev(fresh.compliance, after.compliance).values()) < 1e-9
