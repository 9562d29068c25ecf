"""Pinocchio-native use (issue 10): the user's pin.Model, constraint models, q and MJCF in;
results as Pinocchio frames and motions out.

References: the same robot read from its files (robots/<name>) is the reference of every
"same frequencies" test (an independent path: URDF facts read from the file by
pinflex.io.urdf, closures from robot.yaml by frame name, versus inertias recovered from
the pin.Model and closures from constraint models by joint + placement). The compliance
identity C = sum_k m_k m_k^T / omega_k^2 over all modes is an exact identity of the
generalised eigenproblem (K^-1 = Phi Omega^-2 Phi^T for M-normalised Phi).
"""

from __future__ import annotations

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

import pinflex
from pinflex.errors import ClosureError, ConfigError
from pinflex.io.mjcf import read_mjcf
from pinflex.io.package import tomllib
from pinflex.robot.pose import solve_pose

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
MJCF = Path(__file__).resolve().parent / "data" / "fivebar_mjcf"
CT = pin.ContactType


def pinocchio_objects(name: str, kind: str = "rigid"):
    """The bundled robot as a Pinocchio user holds it: pin.Model, constraint models, flex dict."""
    d = ROBOTS / name
    model = pin.buildModelFromUrdf(str(d / "robot.urdf"))
    # a serial robot (ur5flex) has no robot.yaml: its [actuators] name the actuated joints
    y = yaml.safe_load((d / "robot.yaml").read_text()) if (d / "robot.yaml").exists() else {}
    cons = []
    for (a, b), t in zip(y.get("closed_loop") or [], y.get("type") or [], strict=True):
        fa, fb = model.frames[model.getFrameId(a)], model.frames[model.getFrameId(b)]
        args = (model, fa.parentJoint, fa.placement, fb.parentJoint, fb.placement)
        if kind == "rigid":
            cons.append(pin.RigidConstraintModel(CT.CONTACT_6D if t == "6d" else CT.CONTACT_3D,
                                                 *args, pin.LOCAL))
        else:
            cons.append(pin.FrameAnchorConstraintModel(*args) if t == "6d"
                        else pin.PointAnchorConstraintModel(*args))
    flex = tomllib.loads((d / "flex.toml").read_text())
    return model, cons, flex, list(y.get("name_mot") or flex.get("actuators") or [])


# 3t1r: on the full mesh its three lowest modes move by ~3e-10 relative when the platform's
# centre of mass moves by 1.4e-16 m (measured: robots/3t1r from its files, com + 1.4e-16);
# the inertias recovered from the pin.Model differ from the file's by such round-off
# (measured: 1.6e-9 on the full mesh, 1.1e-11 with the default reduction), hence 1e-8 there.
@pytest.mark.parametrize("name, tol", [("fivebar", 1e-10), ("2prrr", 1e-10),
                                       ("stewart", 1e-10), ("ur5flex", 1e-10),
                                       ("3t1r", 1e-8)])
def test_bundled_robots_through_pinocchio_objects(name, tol):
    model, cons, flex, mot = pinocchio_objects(name)
    robot = pinflex.from_pinocchio(model, cons, flex=flex, actuated=mot)
    ref = pinflex.modes(pinflex.load(name)).frequencies_hz
    f = pinflex.modes(robot).frequencies_hz
    np.testing.assert_allclose(f, ref, rtol=tol, atol=0)
    assert model.nframes == pin.buildModelFromUrdf(str(ROBOTS / name / "robot.urdf")).nframes


def test_pinocchio4_anchor_constraints_and_ids():
    """Frame/PointAnchorConstraintModel and joint ids give the file's frequencies."""
    for name in ("fivebar", "stewart"):
        model, cons, flex, mot = pinocchio_objects(name, kind="anchor")
        ids = [model.getJointId(m) for m in mot]
        robot = pinflex.from_pinocchio(model, cons, flex=flex, actuated=ids)
        ref = pinflex.modes(pinflex.load(name)).frequencies_hz
        np.testing.assert_allclose(pinflex.modes(robot).frequencies_hz, ref, rtol=1e-10)


def test_robot_wrapper_and_flex_path():
    d = ROBOTS / "fivebar"
    model, cons, _, mot = pinocchio_objects("fivebar")
    wrapper = pin.RobotWrapper.BuildFromURDF(str(d / "robot.urdf"), [str(d)])
    robot = pinflex.from_pinocchio(wrapper, cons, flex=d / "flex.toml", actuated=mot,
                                   name="fb")
    assert robot.name == "fb" and robot.visual_model is not None
    ref = pinflex.modes(pinflex.load("fivebar")).frequencies_hz
    np.testing.assert_allclose(pinflex.modes(robot).frequencies_hz, ref, rtol=1e-10)


def test_link_inertias_recovered_from_the_model():
    """Pinocchio merged tool into distal_2's joint: each link's own inertia comes back."""
    model, cons, flex, mot = pinocchio_objects("fivebar")
    robot = pinflex.from_pinocchio(model, cons, flex=flex, actuated=mot)
    ref = pinflex.load("fivebar").urdf.links
    assert model.inertias[model.getJointId("elbow_2")].mass == pytest.approx(
        ref["distal_2"].mass + ref["tool"].mass, rel=1e-15)
    for ln in ("distal_2", "tool", "proximal_1", "dummy"):
        li = robot.urdf.links[ln]
        assert li.mass == pytest.approx(ref[ln].mass, rel=1e-12)
        np.testing.assert_allclose(li.com, ref[ln].com, atol=1e-14)
        np.testing.assert_allclose(li.inertia, ref[ln].inertia, atol=1e-15)
    fj = pinflex.load("fivebar").urdf.joints
    for jn, ji in robot.urdf.joints.items():  # joint placements and limits as the file's
        assert (ji.type, ji.parent, ji.child, ji.lower, ji.upper) == (
            fj[jn].type, fj[jn].parent, fj[jn].child, fj[jn].lower, fj[jn].upper)
        np.testing.assert_allclose(ji.origin, fj[jn].origin, atol=1e-15)


def test_closure_on_a_flexible_link_acts_at_its_anchor_point(tmp_path):
    """A ball constraint anchored at distal_1's far end (joint elbow_1 + 0.35 m) acts at the
    beam's end node: the same as the MJCF connect at anchor 0.35 m in distal_1's frame."""
    model = pin.buildModelFromUrdf(str(ROBOTS / "fivebar" / "robot.urdf"))
    tool = model.frames[model.getFrameId("tool")]
    c = pin.RigidConstraintModel(CT.CONTACT_3D, model, model.getJointId("elbow_1"),
                                 pin.SE3(np.eye(3), np.array([0.35, 0.0, 0.0])),
                                 tool.parentJoint, tool.placement, pin.LOCAL)
    flex = tomllib.loads((ROBOTS / "fivebar" / "flex.toml").read_text())
    robot = pinflex.from_pinocchio(model, [c], flex=flex, actuated=["mot1", "mot2"])
    a, b, _ = robot.closures.pairs[0]
    assert robot.frame_link[a] == "distal_1" and robot.frame_link[b] == "tool"
    xml = (MJCF / "robot.xml").read_text().replace(
        '<weld name="tipweld" body1="dummy" body2="tool"/>',
        '<connect name="tipball" body1="distal_1" body2="tool" anchor="0.35 0 0"/>')
    tmp = tmp_path / "robot.xml"
    tmp.write_text(xml)
    mj = pinflex.load(tmp, flex=MJCF / "flex.toml")
    r1, r2 = pinflex.modes(robot, n=12), pinflex.modes(mj, n=12)
    assert r1.n_mechanisms == r2.n_mechanisms == 1  # the massless dummy spins freely
    np.testing.assert_allclose(r2.frequencies_hz, r1.frequencies_hz, rtol=1e-10)
    # a ball instead of the revolute at the tip: a different (softer) robot
    assert r1.frequencies_hz[0] < pinflex.modes(pinflex.load("fivebar")).frequencies_hz[0]


# ---------------------------------------------------------------- MJCF


def test_mjcf_twin_of_the_fivebar():
    mj = pinflex.load(MJCF)
    assert mj.actuated == ("mot1", "mot2")
    ref = pinflex.modes(pinflex.load("fivebar")).frequencies_hz
    np.testing.assert_allclose(pinflex.modes(mj).frequencies_hz, ref, rtol=1e-10)


def test_mjcf_weld_sits_where_the_file_puts_it():
    """Pinocchio anchors the weld at elbow_2's origin (the far end of distal_2 from the tip);
    pinflex puts it at body2 (the tool) as MuJoCo does."""
    model, _, frame_cons = pin.buildModelAndConstraintsFromMJCF(str(MJCF / "robot.xml"))
    c = frame_cons[0]
    assert model.names[c.joint2_id] == "elbow_2"
    assert np.allclose(c.joint2_placement.translation, 0.0)
    mj = pinflex.load(MJCF)
    d = mj.model.createData()
    q = solve_pose(mj).q
    pin.framesForwardKinematics(mj.model, d, q)
    a, b, kind = mj.closures.pairs[0]
    tool = d.oMf[mj.model.getFrameId("tool")]
    assert kind == "6d" and mj.frame_link[b] == "tool" and mj.frame_link[a] == "dummy"
    for n in (a, b):
        np.testing.assert_allclose(d.oMf[mj.model.getFrameId(n)].translation,
                                   tool.translation, atol=1e-12)
    # Pinocchio's own weld (at elbow_2's origin) is another robot: 34.4 Hz instead of the
    # file's 44.2 Hz (measured), which is why pinflex reads the equality itself.
    other = pinflex.from_pinocchio(model, frame_cons, flex=MJCF / "flex.toml",
                                   actuated=["mot1", "mot2"])
    f_pin = pinflex.modes(other, n=1).frequencies_hz[0]
    f_file = pinflex.modes(mj, n=1).frequencies_hz[0]
    assert abs(f_pin / f_file - 1) > 0.1


def test_mjcf_top_level_body_placement_is_kept(tmp_path):
    """Pinocchio 4.1 drops a jointless top-level body's pos/euler; pinflex puts it back."""
    xml = (MJCF / "robot.xml").read_text().replace(
        '<body name="ground" pos="0 0 0">',
        '<body name="ground" pos="0.1 -0.2 0.5" euler="0.3 0.2 -0.4">')
    tmp = tmp_path / "moved.xml"
    tmp.write_text(xml)
    moved = pinflex.load(tmp, flex=MJCF / "flex.toml")
    H = read_mjcf(tmp).top_bodies["ground"]
    # MuJoCo euler "xyz" (intrinsic), radians: Rx(0.3) Ry(0.2) Rz(-0.4)
    expected = pin.rpy.rpyToMatrix(0.3, 0.0, 0.0) @ pin.rpy.rpyToMatrix(0.0, 0.2, 0.0) \
        @ pin.rpy.rpyToMatrix(0.0, 0.0, -0.4)
    np.testing.assert_allclose(H[:3, :3], expected, atol=1e-15)
    r0, r1 = pinflex.modes(pinflex.load(MJCF)), pinflex.modes(moved)
    np.testing.assert_allclose(r1.frequencies_hz, r0.frequencies_hz, rtol=1e-10)
    d0, d1 = pinflex.load(MJCF).model.createData(), moved.model.createData()
    pin.framesForwardKinematics(pinflex.load(MJCF).model, d0, r0.q)
    pin.framesForwardKinematics(moved.model, d1, r1.q)
    fid = moved.model.getFrameId("tool")
    np.testing.assert_allclose(d1.oMf[fid].translation,
                               H[:3, :3] @ d0.oMf[fid].translation + H[:3, 3], atol=1e-12)


@pytest.mark.parametrize("placement, words", [
    ('quat="0 0 0 0"', "ground.*quat.*is zero"),
    ('axisangle="0 0 0 30"', "ground.*axisangle axis.*is zero"),
    ('quat="1 nan 0 0"', "ground.*quat.*not finite"),
    ('pos="0 inf 0"', "ground.*pos.*not finite"),
])
def test_mjcf_placement_that_gives_no_rotation(tmp_path, placement, words):
    """A zero quaternion or axis was normalised to NaN (a RuntimeWarning, then a NaN
    placement); NaN and inf were read as numbers. Each is one line naming the body."""
    xml = (MJCF / "robot.xml").read_text().replace(
        '<body name="ground" pos="0 0 0">', f'<body name="ground" {placement}>')
    tmp = tmp_path / "bad.xml"
    tmp.write_text(xml)
    with pytest.raises(pinflex.PinflexError, match=words) as err:
        pinflex.load(tmp, flex=MJCF / "flex.toml")
    assert "\n" not in str(err.value)
    big = tmp_path / "big.xml"  # a huge quaternion is a direction like any other
    big.write_text(xml.replace(placement, 'quat="1e300 0 0 0"'))
    np.testing.assert_array_equal(read_mjcf(big).top_bodies["ground"][:3, :3], np.eye(3))


def test_mjcf_on_the_command_line():
    out = subprocess.run(
        [sys.executable, "-m", "pinflex", "modes", str(MJCF / "robot.xml"), "--flex",
         str(MJCF / "flex.toml"), "--json", "-n", "3"],
        capture_output=True, text=True, check=True, cwd=REPO,
        env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"},
    )
    import json

    got = json.loads(out.stdout)["frequencies_hz"]
    ref = pinflex.modes(pinflex.load("fivebar"), n=3).frequencies_hz
    np.testing.assert_allclose(got, ref, rtol=1e-10)


# ---------------------------------------------------------------- q given


def test_modes_at_the_users_q():
    robot = pinflex.load("fivebar")
    q = solve_pose(robot, "offset").q
    ref = pinflex.modes(robot, "offset")
    res = pinflex.modes(robot, q=q)
    assert res.pose == "q"
    np.testing.assert_array_equal(res.frequencies_hz, ref.frequencies_hz)
    np.testing.assert_array_equal(pinflex.Analyzer(robot).modes(q=q).frequencies_hz,
                                  ref.frequencies_hz)
    st = pinflex.stiffness(robot, "tool", q=q)
    np.testing.assert_array_equal(st.stiffness, pinflex.stiffness(robot, "tool", "offset")
                                  .stiffness)


def test_open_q_refused():
    robot = pinflex.load("fivebar")
    q = pin.neutral(robot.model)
    q[robot.model.joints[robot.joint_id("elbow_1")].idx_q] += 0.01
    with pytest.raises(ClosureError, match=r"closure \[dummy, tool\] is open .* gap [0-9.e-]+ m"):
        pinflex.modes(robot, q=q)
    with pytest.raises(ClosureError, match="is open"):
        pinflex.stiffness(robot, "tool", q=q)
    with pytest.raises(ConfigError, match="expected 5"):
        pinflex.modes(robot, q=np.zeros(3))
    with pytest.raises(ConfigError, match="either a pose or q"):
        pinflex.modes(robot, "home", q=pin.neutral(robot.model))


# ---------------------------------------------------------------- results


@pytest.mark.parametrize("name, frame", [("fivebar", "tool"), ("ur5flex", "tool0")])
def test_compliance_identity(name, frame):
    """sum over ALL modes of m_k m_k^T / omega_k^2 = the frame's compliance (full mesh)."""
    robot = pinflex.load(name)
    res = pinflex.modes(robot, n=100000, formulation="exact", reduce=False)
    assert res.n_mechanisms == 0 and res.frequencies_hz.size == res.dofs
    om2 = (2 * np.pi * res.frequencies_hz) ** 2
    for ref in (pin.LOCAL, pin.LOCAL_WORLD_ALIGNED, pin.WORLD):
        C = np.zeros((6, 6))
        for k in range(1, res.frequencies_hz.size + 1):
            m = res.frame_motion(frame, k, reference=ref).vector
            C += np.outer(m, m) / om2[k - 1]
        st = pinflex.stiffness(robot, frame, q=res.q, formulation="exact", reduce=False,
                               reference=ref)
        np.testing.assert_allclose(C, st.compliance, rtol=0, atol=1e-9 * np.abs(C).max())


def test_frame_motion_references_and_ids():
    robot = pinflex.load("fivebar")
    res = pinflex.modes(robot, n=3)
    fid = robot.model.getFrameId("tool")
    d = robot.model.createData()
    pin.framesForwardKinematics(robot.model, d, res.q)
    M = d.oMf[fid]
    loc = res.frame_motion(fid, 1)
    lwa = res.frame_motion("tool", 1, pin.LOCAL_WORLD_ALIGNED)
    wor = res.frame_motion("tool", 1, pin.WORLD)
    # Pinocchio's own changes of reference: LWA = R * LOCAL; WORLD = oMf.act(LOCAL)
    np.testing.assert_allclose(lwa.linear, M.rotation @ loc.linear, atol=1e-14)
    np.testing.assert_allclose(wor.vector, M.act(loc).vector, atol=1e-14)
    with pytest.raises(ConfigError, match="reference"):
        res.frame_motion("tool", 1, reference="world")
    with pytest.raises(ConfigError, match="mode 4 does not exist"):
        res.frame_motion("tool", 4)


def test_dq_zero_on_locked_actuators():
    robot = pinflex.load("fivebar")
    res = pinflex.modes(robot, n=4)
    for k in range(1, 5):
        dq = res.dq(k)
        assert dq.shape == (robot.model.nv,)
        for m in ("mot1", "mot2"):
            assert dq[robot.model.joints[robot.joint_id(m)].idx_v] == 0.0
        assert np.abs(dq).max() > 0.0
    # an elastic actuator moves: mot1 sprung, its coordinate is the mode's joint coordinate
    res = pinflex.modes(robot, n=2, stiffness={"mot1": 50.0})
    th = res.joint_coordinates(1)
    key = next(k for k in th if "mot1" in k.split("+"))
    assert res.dq(1)[robot.model.joints[robot.joint_id("mot1")].idx_v] == th[key][0]


def test_stiffness_by_id_reference_and_force():
    robot = pinflex.load("fivebar")
    fid = robot.model.getFrameId("tool")
    a = pinflex.stiffness(robot, fid)
    b = pinflex.stiffness(robot, "tool")
    np.testing.assert_array_equal(a.stiffness, b.stiffness)
    assert a.frame == "tool" and a.reference == "LOCAL"
    f = pin.Force(np.array([1.0, 2.0, 0.0]), np.array([0.0, 0.0, 0.1]))
    mo = b.motion(f)
    np.testing.assert_allclose(mo.vector, b.compliance @ f.vector, rtol=1e-14)
    res = pinflex.modes(robot, n=2)
    s = pinflex.stiffness_of(res, "tool", reference=pin.WORLD)
    np.testing.assert_allclose(
        s.stiffness, pinflex.stiffness(robot, "tool", reference=pin.WORLD).stiffness,
        rtol=1e-12, atol=1e-9 * np.abs(s.stiffness).max())


def test_result_keeps_its_robot():
    robot = pinflex.load("fivebar")
    res = pinflex.modes(robot, n=2)
    assert res.robot == "fivebar" and res.robot_object is robot
    assert res.to_dict()["robot"] == "fivebar"
    back = pickle.loads(pickle.dumps(res))
    assert back.robot_object is None
    np.testing.assert_array_equal(back.frequencies_hz, res.frequencies_hz)
    from pinflex.viz.frames import mode_frames

    fr = mode_frames(res, 1, n_frames=2)  # no robot= needed
    assert fr is not None


# ---------------------------------------------------------------- example-robot-data


UR5_FLEX = {
    "materials": {"al": {"E": 70e9, "nu": 0.33, "rho": 2700.0}},
    "defaults": {"material": "al"},
    "links": {"forearm_link": {"section": {"shape": "tube", "outer_radius": 0.04,
                                           "inner_radius": 0.035}}},
    "actuators": {j: "locked" for j in ("shoulder_pan_joint", "shoulder_lift_joint",
                                        "elbow_joint", "wrist_1_joint", "wrist_2_joint",
                                        "wrist_3_joint")},
}


def test_example_robot_data_by_name(monkeypatch):
    import example_robot_data as erd

    robot = pinflex.load("ur5", flex=UR5_FLEX)
    assert robot.name == "ur5" and robot.model.nq == erd.load("ur5").model.nq
    assert robot.visual_model is not None
    res = pinflex.modes(robot, n=3)
    assert res.n_mechanisms == 0 and np.all(res.frequencies_hz > 0)
    # the same through from_pinocchio with the RobotWrapper (the path load takes)
    r2 = pinflex.from_pinocchio(erd.load("ur5"), (), flex=UR5_FLEX)
    np.testing.assert_allclose(pinflex.modes(r2, n=3).frequencies_hz, res.frequencies_hz,
                               rtol=1e-12)
    # bundled names win over example-robot-data names: example-robot-data is not asked
    def refuse(*args, **kw):
        raise AssertionError("example_robot_data.load called for a bundled name")

    monkeypatch.setattr(erd, "load", refuse)
    path = pinflex.load("ur5flex").urdf.path
    assert (path.parent.name, path.name) == ("ur5flex", "robot.urdf")


def test_unknown_robot_name():
    with pytest.raises(pinflex.PinflexError, match="no such robot"):
        pinflex.load("no_such_robot_xyz")


def test_model_built_in_code_cantilever_with_tip_mass():
    """A pin.Model built with addJoint/appendBodyToJoint only (no frames): a clamped steel
    rod (actuator locked) with a 2 kg point mass fixed at its tip (joint locked).
    Reference: the Euler-Bernoulli cantilever with a tip mass M (Blevins, Formulas for
    natural frequency and mode shape, table 8-1):
    1 + cos(l) cosh(l) + (M / (rho A L)) l (cos(l) sinh(l) - sin(l) cosh(l)) = 0,
    omega = l^2 sqrt(E I / (rho A L^4))."""
    from scipy.optimize import brentq

    L, M, r, E, rho = 0.5, 2.0, 0.01, 210e9, 7800.0
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "mot")
    model.appendBodyToJoint(j1, pin.Inertia(1.0, np.array([L / 2, 0, 0]), np.eye(3) * 1e-3),
                            pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([L, 0, 0])), "tip")
    model.appendBodyToJoint(j2, pin.Inertia(M, np.zeros(3), np.zeros((3, 3))),
                            pin.SE3.Identity())
    flex = {"materials": {"steel": {"E": E, "nu": 0.3, "rho": rho}},
            "defaults": {"material": "steel", "elements": 16},
            "links": {"mot": {"section": {"shape": "circle", "radius": r}}}}
    robot = pinflex.from_pinocchio(model, [], flex=flex, actuated=["mot"])
    assert robot.urdf.links["tip"].mass == M and robot.urdf.joints["tip"].parent == "mot"
    res = pinflex.modes(robot, n=2, stiffness={"tip": "locked"})
    A, I = np.pi * r**2, np.pi * r**4 / 4
    mu = M / (rho * A * L)
    lam = brentq(lambda x: 1 + np.cos(x) * np.cosh(x)
                 + mu * x * (np.cos(x) * np.sinh(x) - np.sin(x) * np.cosh(x)), 0.5, 1.8)
    f_ref = lam**2 * np.sqrt(E * I / (rho * A * L**4)) / (2 * np.pi)
    np.testing.assert_allclose(res.frequencies_hz, [f_ref, f_ref], rtol=1e-5)


def test_load_urdf_with_constraint_list():
    """load(urdf, closures=[...]) and load(pin.Model, closures=[...])."""
    d = ROBOTS / "fivebar"
    model, cons, flex, _ = pinocchio_objects("fivebar")
    ref = pinflex.modes(pinflex.load("fivebar")).frequencies_hz
    for robot in (pinflex.load(d / "robot.urdf", closures=[("dummy", "tool", "6d")],
                               flex=d / "flex.toml"),
                  pinflex.load(d / "robot.urdf", closures=cons, flex=flex),
                  pinflex.load(model, closures=cons, flex=flex)):
        assert robot.actuated == ("mot1", "mot2")  # flex's [actuators]
        np.testing.assert_allclose(pinflex.modes(robot).frequencies_hz, ref, rtol=1e-10)


def test_drawing_a_robot_built_from_pinocchio_objects():
    """Its visuals come from the Pinocchio visual model: placed as the URDF's (round-off)."""
    from pinflex.viz.frames import mode_frames

    model, cons, flex, mot = pinocchio_objects("fivebar")
    vis = pin.buildGeomFromUrdf(model, str(ROBOTS / "fivebar" / "robot.urdf"),
                                pin.GeometryType.VISUAL)
    robot = pinflex.from_pinocchio(model, cons, flex=flex, actuated=mot, visual_model=vis)
    fr = mode_frames(pinflex.modes(robot, n=1), 1, n_frames=4)
    ref = mode_frames(pinflex.modes(pinflex.load("fivebar"), n=1), 1, n_frames=4)
    assert sorted(v.kind for v in fr.visuals) == sorted(v.kind for v in ref.visuals)
    np.testing.assert_allclose(np.array(list(fr.placements.values())),
                               np.array(list(ref.placements.values())), atol=1e-12)
    bare = pinflex.from_pinocchio(model, cons, flex=flex, actuated=mot)
    assert mode_frames(pinflex.modes(bare, n=1), 1, n_frames=2).visuals == ()
    mj = mode_frames(pinflex.modes(pinflex.load(MJCF), n=1), 1, n_frames=2)
    assert sorted(v.kind for v in mj.visuals) == ["box", "cylinder"]


def test_mjcf_several_top_level_bodies_refused(tmp_path):
    """Pinocchio 4.1's MJCF parser reads only the first top-level body (measured: the
    second body's subtree is missing from the model), so pinflex refuses such a file."""
    s = (MJCF / "robot.xml").read_text()
    i, j = s.index('      <body name="proximal_2"'), s.index("    </body>\n  </worldbody>")
    tmp = tmp_path / "two.xml"
    tmp.write_text(s[:i] + '    </body>\n    <body name="ground2">\n' + s[i:])
    assert j > i
    with pytest.raises(pinflex.PinflexError, match="'ground2' is dropped .* one root body"):
        pinflex.load(tmp, flex=MJCF / "flex.toml")


def test_bodies_fixed_to_the_world_in_code_are_ground():
    """A model built in code with two BODY frames on the universe: both are the ground."""
    model = pin.Model()
    model.addBodyFrame("base", 0, pin.SE3.Identity(), 0)
    b2 = model.addBodyFrame("pedestal", 0, pin.SE3(np.eye(3), np.array([0.0, 0, 0.1])), 0)
    j = model.addJoint(0, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([0.0, 0, 0.1])),
                       "mot")
    model.appendBodyToJoint(j, pin.Inertia(1.0, np.zeros(3), np.eye(3) * 1e-3),
                            pin.SE3.Identity())
    model.addJointFrame(j, b2)
    robot = pinflex.from_pinocchio(model, [], actuated=[])
    assert robot.urdf.root == "base"
    assert robot.urdf.joints["mot"].parent == "pedestal"
    assert robot.urdf.joints["pedestal_fixed"].type == "fixed"
    from pinflex.robot.topology import link_body

    assert link_body(robot, "pedestal") == link_body(robot, "base") == "ground"


def test_dq_and_frame_motion_agree_with_pinocchio_jacobian():
    """Rigid links, elastic joints (ur5flex with its links rigid): a mode is a pure joint
    motion, so Pinocchio's own frame Jacobian maps dq to the frame's motion, in each
    reference (getFrameJacobian(model, data, frame, reference) @ dq = frame_motion)."""
    flex = tomllib.loads((ROBOTS / "ur5flex" / "flex.toml").read_text())
    flex["links"] = {}
    model = pin.buildModelFromUrdf(str(ROBOTS / "ur5flex" / "robot.urdf"))
    robot = pinflex.from_pinocchio(model, [], flex=flex, actuated=list(flex["actuators"]))
    res = pinflex.modes(robot, n=6)
    assert res.frequencies_hz.size == 6 and res.n_mechanisms == 0
    data = robot.model.createData()
    pin.computeJointJacobians(robot.model, data, res.q)
    pin.updateFramePlacements(robot.model, data)
    fid = robot.model.getFrameId("tool0")
    for ref in (pin.LOCAL, pin.LOCAL_WORLD_ALIGNED, pin.WORLD):
        J = pin.getFrameJacobian(robot.model, data, fid, ref)
        for k in range(1, 7):
            v = res.frame_motion("tool0", k, reference=ref).vector
            np.testing.assert_allclose(J @ res.dq(k), v, atol=1e-12 * np.abs(v).max())
