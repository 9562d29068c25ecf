"""From Pinocchio: the user's model, loop constraint and configuration in; Pinocchio motions out.

Run: python examples/from_pinocchio.py     (PINFLEX_VIEW=1 also plays mode 1 in meshcat)
"""

import os

import numpy as np
import pinocchio as pin

import pinflex
from pinflex.robot.bundled import find_bundled

# 1. The user's Pinocchio objects: the planar five-bar's tree and its loop closure, a weld
#    of the frames "dummy" (end of distal_1) and "tool" (end of distal_2) at the tip.
pkg = find_bundled("fivebar")
urdf = str(pkg / "robot.urdf")
model = pin.buildModelFromUrdf(urdf)
visual = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL)
fa = model.frames[model.getFrameId("dummy")]
fb = model.frames[model.getFrameId("tool")]
loop = pin.RigidConstraintModel(pin.ContactType.CONTACT_6D, model, fa.parentJoint,
                                fa.placement, fb.parentJoint, fb.placement, pin.LOCAL)

# 2. The user's own configuration: motors turned, loop closed by Gauss-Newton on
#    Pinocchio's constraint residual and Jacobian (passive joints only).
data, cdata = model.createData(), loop.createData()
motors = [model.joints[model.getJointId(n)].idx_v for n in ("mot1", "mot2")]
passive = [i for i in range(model.nv) if i not in motors]
q = pin.neutral(model)
q[motors] = [0.15, 0.05]  # [rad]; revolute joints: q and v indices agree
for _ in range(50):
    pin.forwardKinematics(model, data, q)
    pin.computeJointJacobians(model, data, q)
    loop.calc(model, data, cdata)
    err = pin.log6(cdata.c1Mc2).vector
    if np.linalg.norm(err) < 1e-13:
        break
    J = pin.getConstraintJacobian(model, data, loop, cdata)
    step = np.zeros(model.nv)
    step[passive] = np.linalg.lstsq(J[:, passive], err, rcond=None)[0]
    q = pin.integrate(model, q, step)

# 3. pinflex: flexible links from flex.toml (a path or the dict tomllib gives), motors locked.
robot = pinflex.from_pinocchio(model, [loop], flex=pkg / "flex.toml",
                               actuated=["mot1", "mot2"], visual_model=visual)
res = pinflex.modes(robot, q=q, n=4)  # at the user's q: the loop is checked, not re-solved
print("frequencies [Hz]:", np.round(res.frequencies_hz, 2))
tool = res.frame_motion("tool", 1, reference=pin.LOCAL_WORLD_ALIGNED)  # a pin.Motion
print("mode 1 at the tool: linear", np.round(tool.linear, 4), "angular", np.round(tool.angular, 4))
print("mode 2 (in-plane) as dq, motors locked at 0:", np.round(res.dq(2), 3))
k = pinflex.stiffness(robot, "tool", q=q, reference=pin.LOCAL_WORLD_ALIGNED)
push = pin.Force(np.array([10.0, 0.0, 0.0]), np.zeros(3))  # 10 N along world x
print("tool deflection under 10 N [m]:", k.motion(push).linear)

# 4. The mode played in the user's own MeshcatVisualizer (only when asked: starts a server).
if os.environ.get("PINFLEX_VIEW"):
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(model, pin.GeometryModel(), visual)
    viz.initViewer(open=True)
    viz.loadViewerModel()
    viz.display(q)
    pinflex.viz.animate(res, 1, viz=viz)
