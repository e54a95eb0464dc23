"""Robot models (Pinocchio), named frames, and closed-form S-R-S inverse kinematics."""

from humanlike.kinematics.human_arm import load_human_arm
from humanlike.kinematics.robot import Robot, load_urdf
from humanlike.kinematics.srs import ArmFrames, SRSArm, as_pose
from humanlike.kinematics.srs_ik import SRSGeometry

__all__ = [
    "ArmFrames",
    "Robot",
    "SRSArm",
    "SRSGeometry",
    "as_pose",
    "load_human_arm",
    "load_urdf",
]
