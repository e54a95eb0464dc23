"""Robot models (Pinocchio), named frames, and closed-form S-R-S inverse kinematics."""

from humanlike.kinematics.registry import available_robots, load_robot, robot_info
from humanlike.kinematics.robot import Robot, load_urdf

__all__ = ["Robot", "available_robots", "load_robot", "load_urdf", "robot_info"]
