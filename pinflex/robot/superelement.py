"""Super-elements made from a detailed model of a link: Guyan or Craig-Bampton.

A flexible link of a robot package is meshed finely with its own section and material
(or a taper), reduced onto its two ends, and written in the link's URDF frame with the
DOF order of the spec ([ux uy uz rx ry rz] of end 1, then end 2, then any Craig-Bampton
modal coordinates), ready for ``beam = "superelement"`` in flex.toml.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from pinflex.core.assembly import beam_axes, local_link_matrices
from pinflex.core.reduction import craig_bampton, guyan
from pinflex.errors import ConfigError, ModelError
from pinflex.io.matrices import write_superelement
from pinflex.options import check_count
from pinflex.robot.pose import solve_pose
from pinflex.robot.robot import Robot
from pinflex.robot.structure import Options, structure_at

FloatArray = NDArray[np.float64]

METHODS = ("guyan", "craig-bampton")


def link_superelement(
    robot: Robot, link: str, method: str = "guyan", modes: int = 0, elements: int = 20
) -> tuple[FloatArray, FloatArray]:
    """Reduced stiffness and mass of a flexible link, in its URDF frame.

    Args:
        robot: the robot (the link must be flexible in its flex.toml).
        link: link name.
        method: "guyan" (12x12) or "craig-bampton" (12 + ``modes``).
        modes: fixed-interface modes kept by Craig-Bampton.
        elements: elements of the detailed mesh.

    Returns:
        (K, M), each (12 + e, 12 + e).

    Raises:
        ConfigError: unknown method or link; ModelError: the link has attachments between
            its ends (a super-element has two nodes).
    """
    check_count(elements, "elements", 1)  # before anything is written
    check_count(modes, "modes", 0)
    if method not in METHODS:
        raise ConfigError(f"method {method!r} is unknown; valid: {', '.join(METHODS)}")
    spec = robot.flex.links.get(link)
    if spec is None or spec.rigid:
        flex = [n for n, s in robot.flex.links.items() if not s.rigid]
        raise ConfigError(f"link {link!r} is not a flexible link of {robot.flex.source} "
                          f"(flexible: {', '.join(flex) or 'none'})")
    pose = solve_pose(robot)
    beam_kind = spec.beam if spec.beam in ("euler", "timoshenko") else None
    s = structure_at(robot, pose.q, Options(beam=beam_kind or "euler", elements=elements))
    b = next(x for x in s.beams if x.name == link)
    stations = np.linalg.norm(b.nodes - b.nodes[0], axis=1)
    L = stations[-1]
    inner = stations[(stations > 1e-9 * L) & (stations < L * (1 - 1e-9))]
    if inner.size and np.any(np.abs(np.diff(np.diff(stations))) > 1e-6 * L):
        raise ModelError(f"link {link!r} has attachments between its ends: a super-element "
                         f"has two nodes")
    Kl, Ml = local_link_matrices(b)
    m = b.nodes.shape[0]
    boundary = list(range(6)) + list(range(6 * (m - 1), 6 * m))
    if method == "guyan":
        Kr, Mr, _ = guyan(Kl, Ml, boundary)
    else:
        Kr, Mr, _ = craig_bampton(Kl, Ml, boundary, int(modes))
    # From the beam's local axes to the link's URDF frame.
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, pose.q)
    R_link = data.oMf[robot.model.getFrameId(link, pin.FrameType.BODY)].rotation
    Q = beam_axes(b) @ R_link  # u_beam_local = Q u_link
    T = np.eye(Kr.shape[0])
    for k in range(4):
        T[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = Q
    K = T.T @ Kr @ T
    M = T.T @ Mr @ T
    return 0.5 * (K + K.T), 0.5 * (M + M.T)


def write_link_superelement(robot: Robot, link: str, path: str | Path, method: str = "guyan",
                            modes: int = 0, elements: int = 20) -> object:
    """Reduce a link (:func:`link_superelement`) and write it (.npz, .mtx pair or .pch).

    Returns:
        The flex.toml ``superelement`` value that reads the file(s) back.
    """
    K, M = link_superelement(robot, link, method, modes, elements)
    return write_superelement(path, K, M)
