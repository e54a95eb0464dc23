"""Robot models (Pinocchio), named frames, 7-DoF arms and closed-form S-R-S inverse kinematics."""

from humanlike.kinematics.arm import Arm, ArmFrames, PointSpec
from humanlike.kinematics.human_arm import load_human_arm
from humanlike.kinematics.robot import Robot, load_urdf
from humanlike.kinematics.srs import SRSArm, as_pose
from humanlike.kinematics.srs_ik import SRSGeometry
from humanlike.kinematics.urdf_arm import load_arm

__all__ = [
    "Arm",
    "ArmFrames",
    "PointSpec",
    "Robot",
    "SRSArm",
    "SRSGeometry",
    "as_pose",
    "load_arm",
    "load_human_arm",
    "load_urdf",
]
