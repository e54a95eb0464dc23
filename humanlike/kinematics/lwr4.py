"""The KUKA LWR4+-like arm of ``robots/kuka_lwr4``."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from humanlike._checks import check_rotation
from humanlike.exceptions import DegenerateGeometryError, IKError
from humanlike.kinematics.resources import robot_dir
from humanlike.kinematics.robot import load_urdf
from humanlike.kinematics.srs import SRSArm
from humanlike.swivel.geometry import DOWN

__all__ = ["LWR4_HOME_POSE", "LWR4_HOME_PSI", "load_kuka_lwr4"]

LWR4_HOME_POSE = (np.array([0.6, 0.0, 0.5]), pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0))
"""Hand pose ``(p (3,) [m], R (3, 3))`` of the LWR4's home: 0.6 m forward, 0.5 m up, the flange
pointing forward (the impedance and null-space scenarios hold it)."""

LWR4_HOME_PSI = 1.75
"""Swivel angle of the LWR4's home [rad] (elbow out and up, well inside the joint ranges)."""


def load_kuka_lwr4(base_rotation: ArrayLike | None = None) -> SRSArm:
    """Load the 7-DoF KUKA LWR4+-like arm (base frame z up, flange frame ``lwr_flange``).

    Shoulder centre at joint A2 (0.3105 m above the base), elbow centre at A4, wrist centre at A6.
    ``home`` is the closed-form IK solution for :data:`LWR4_HOME_POSE` at :data:`LWR4_HOME_PSI`
    (in the base frame, also for a rotated base; where a rotated base's swivel reference makes
    that IK fail, ``home`` stays the middle of the joint ranges).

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
    arm = SRSArm(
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
    # home: the hand at LWR4_HOME_POSE with psi = LWR4_HOME_PSI (the start of the scenarios)
    try:
        arm.home = arm.ik(pin.SE3(LWR4_HOME_POSE[1], LWR4_HOME_POSE[0]), LWR4_HOME_PSI)
    except (IKError, DegenerateGeometryError):  # a mount whose reference forbids that psi
        pass  # keep the middle of the joint ranges
    return arm
