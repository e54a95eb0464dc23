"""The KUKA LWR4+-like arm of ``robots/kuka_lwr4``."""

from __future__ import annotations

from humanlike.kinematics.resources import robot_dir
from humanlike.kinematics.robot import load_urdf
from humanlike.kinematics.srs import SRSArm

__all__ = ["load_kuka_lwr4"]


def load_kuka_lwr4() -> SRSArm:
    """Load the 7-DoF KUKA LWR4+-like arm (base frame z up, flange frame ``lwr_flange``).

    Shoulder centre at joint A2 (0.3105 m above the base), elbow centre at A4, wrist centre at A6.
    """
    path = robot_dir("kuka_lwr4") / "kuka_lwr4.urdf"
    model = load_urdf(path)
    return SRSArm(
        "kuka_lwr4",
        model,
        shoulder_joint="lwr_a2",
        elbow_joint="lwr_a4",
        wrist_joint="lwr_a6",
        hand_frame="lwr_flange",
        urdf_path=path,
        description="KUKA LWR4+-like 7-DoF S-R-S arm",
    )
