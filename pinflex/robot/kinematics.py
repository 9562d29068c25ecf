"""One Pinocchio ``Data`` per Robot and thread, reused pose after pose, and one at neutral.

``model.createData()`` costs more than the kinematics of a pose (58 us against 2 us for
the 6-UPS), so the per-pose path (:mod:`pinflex.robot.pose`,
:mod:`pinflex.robot.structure`) fills one kept in ``robot.cache``. It is scratch space,
not a result: every reader first recomputes what it reads (forward kinematics, frame
placements, joint Jacobians) and copies what it keeps, so nothing depends on what ran
before. Keyed by the thread, so that threads sharing a Robot never share a Data; a
pickled Robot carries none (it is made again on first use). The other, at the robot's
neutral configuration, is where what a Robot finds once from its geometry is found
(:func:`neutral_data`).
"""

from __future__ import annotations

import threading
from typing import Any, cast

import pinocchio as pin

from pinflex.robot.robot import Robot


class _Scratch:
    """Holds a Pinocchio Data; pickles as empty."""

    def __init__(self) -> None:
        self.data: pin.Data | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.data = None


def _holder(robot: Robot, what: str) -> _Scratch:
    """The holder of one of the Robot's kept Data for this thread (made on first use)."""
    key = (what, threading.get_ident())
    holder = cast("_Scratch | None", robot.cache.get(key))
    if holder is None:
        holder = robot.cache[key] = _Scratch()
    return holder


def scratch_data(robot: Robot) -> pin.Data:
    """The Robot's Pinocchio data for this thread (created on first use)."""
    holder = _holder(robot, "pinocchio data")
    if holder.data is None:
        holder.data = robot.model.createData()
    return holder.data


def neutral_data(robot: Robot) -> pin.Data:
    """The Robot's Pinocchio data at its neutral configuration, frames placed (this thread's).

    Where what is found once per Robot from the geometry (the compound joints, the links'
    beams in their own frames) is found: always at the same configuration, so that a
    pose's answer is the same bits whatever pose was analysed first. The neutral
    configuration need not close the loops: what is found there are placements on one
    body, the same at every configuration (:func:`pinflex.robot.plan.plan`,
    :mod:`pinflex.robot.structure`); the closure Newton's size of the robot is read there
    too (:mod:`pinflex.robot.pose`). Made on first use and kept, as :func:`scratch_data`;
    its readers only place frames, which leaves it at the neutral configuration.
    """
    holder = _holder(robot, "neutral data")
    if holder.data is None:
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, pin.neutral(robot.model))
        holder.data = data
    return holder.data
