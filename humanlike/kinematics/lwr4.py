"""The KUKA LWR4+-like arm of ``robots/kuka_lwr4``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from humanlike._checks import check_rotation
from humanlike.kinematics.resources import robot_dir
from humanlike.kinematics.robot import load_urdf
from humanlike.kinematics.srs import SRSArm
from humanlike.swivel.geometry import DOWN

__all__ = ["load_kuka_lwr4"]


def load_kuka_lwr4(base_rotation: ArrayLike | None = None) -> SRSArm:
    """Load the 7-DoF KUKA LWR4+-like arm (base frame z up, flange frame ``lwr_flange``).

    Shoulder centre at joint A2 (0.3105 m above the base), elbow centre at A4, wrist centre at A6.

    Args:
        base_rotation: Rotation ``R_m`` (3, 3) of the base in the world for an arm mounted other
            than upright (None: upright, the URDF's frame is the world). The URDF is untouched;
            the model's gravity and the swivel reference (gravity down) are expressed in the
            rotated base: ``R_m^T (0, 0, -g)`` and ``R_m^T (0, 0, -1)``.

    Raises:
        InvalidInputError: ``base_rotation`` is not a rotation matrix.
    """
    path = robot_dir("kuka_lwr4") / "kuka_lwr4.urdf"
    model = load_urdf(path)
    reference = DOWN
    description = "KUKA LWR4+-like 7-DoF S-R-S arm"
    if base_rotation is not None:
        R_m = check_rotation(base_rotation, "base_rotation")
        g = np.linalg.norm(model.gravity.linear)
        model.gravity = pin.Motion(R_m.T @ (g * DOWN), np.zeros(3))
        reference = R_m.T @ DOWN
        description = f"kuka_lwr4 mounted with base rotation {np.round(R_m, 3).tolist()}"
    return SRSArm(
        "kuka_lwr4",
        model,
        shoulder_joint="lwr_a2",
        elbow_joint="lwr_a4",
        wrist_joint="lwr_a6",
        hand_frame="lwr_flange",
        urdf_path=path,
        description=description,
        swivel_reference=reference,
    )
