"""The Pinocchio adapter: a loaded robot, its poses, and its structure at a pose."""

from pinflex.robot.robot import Robot, load

__all__ = ["Robot", "load"]
