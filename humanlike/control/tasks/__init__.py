"""Tasks of the velocity QP, one per file (the pink design): error, Jacobian, weighted rows."""

from humanlike.control.tasks.hand_pose_task import HandPoseTask, as_target_pose
from humanlike.control.tasks.posture_task import PostureTask
from humanlike.control.tasks.swivel_task import SwivelTask
from humanlike.control.tasks.task import Task

__all__ = ["HandPoseTask", "PostureTask", "SwivelTask", "Task", "as_target_pose"]
