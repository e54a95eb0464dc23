"""The Franka Emika Panda of example-robot-data, as a 7-DoF :class:`~humanlike.kinematics.Arm`.

The URDF is read at run time from the installed ``example-robot-data`` pip package
(``panda_description/urdf/panda.urdf``, Apache-2.0, from frankaemika/franka_ros); humanlike ships
no copy. ``robots/panda/README.md`` documents every choice made here:

* the gripper's two finger joints are locked (closed, 0 m): the arm keeps its 7 joints and the
  hand's and fingers' masses ride on link 7;
* the hand frame is ``panda_hand_tcp``, the tool centre point between the fingertips (0.1034 m
  beyond the hand flange, 0.2104 m beyond the link-7 origin);
* S is the origin of ``panda_joint2`` (axes 1, 2 and 3 meet there, 0.333 m above the base), E the
  origin of ``panda_joint4`` (on axis 4, 0.0825 m off the upper-arm line) and W the origin of
  ``panda_joint6`` (axes 5 and 6 meet there). Joints 1-3 turn E about S and joint 4 turns W about
  an axis through E, so |E - S| = 0.3266 m and |W - E| = 0.3928 m for every configuration; W
  does not lie on axis 7 (0.088 m off it), so the hand turns about an axis that misses W;
* ``home`` (:data:`PANDA_HOME`) holds the tool pointing down 0.35 m in front of the base, 0.5 m
  up, with the elbow up and out to the robot's right (psi = -2.6 rad), away from psi = +-pi (the
  elbow straight up, as in Franka's "ready" configuration), from the joint limits and from the
  shoulder and wrist singularities (q2 = 0, q6 = 0).

There is no closed-form IK (the Panda is not S-R-S); :meth:`Arm.ik` is numeric.
"""

from __future__ import annotations

import numpy as np

from humanlike.kinematics.arm import Arm
from humanlike.kinematics.resources import example_robot_data_path
from humanlike.kinematics.robot import load_urdf
from humanlike.kinematics.urdf_arm import reduce_to_chain

__all__ = [
    "PANDA_HOME",
    "PANDA_HOME_POSE",
    "PANDA_HOME_PSI",
    "PANDA_READY",
    "PANDA_URDF",
    "load_panda",
]

PANDA_URDF = "panda_description/urdf/panda.urdf"
"""Path of the Panda URDF inside example-robot-data's ``robots/`` folder."""

PANDA_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
"""Franka's "ready" configuration [rad] (hand pointing down, elbow straight up: psi = pi)."""

PANDA_HOME_POSE = (np.array([0.35, 0.0, 0.5]), np.diag([1.0, -1.0, -1.0]))
"""Hand pose ``(p (3,) [m], R (3, 3))`` of the Panda's home: 0.35 m forward, 0.5 m up, the tool
pointing down (as in Franka's "ready" configuration)."""

PANDA_HOME_PSI = -2.6
"""Swivel angle of the Panda's home [rad]: the elbow up and out to the robot's right (-y)."""

PANDA_HOME = np.array([0.692, -0.748, -0.455, -2.22, -0.304, 1.527, 1.12])
"""Home configuration [rad]: the numeric IK solution (``Arm.ik``) for :data:`PANDA_HOME_POSE`
with :data:`PANDA_HOME_PSI`, rounded to 1e-3 rad (psi -2.5996 rad; the hand within 0.3 mm and
0.001 rad of the pose). See robots/panda/README.md for how it was chosen."""


def load_panda() -> Arm:
    """Load the 7-DoF Franka Panda (base frame z up, hand frame ``panda_hand_tcp``).

    Raises:
        RobotModelError: example-robot-data is not installed or its URDF cannot be read.
    """
    path = example_robot_data_path(PANDA_URDF)
    model = reduce_to_chain(load_urdf(path), "panda_hand_tcp", "panda")
    return Arm(
        "panda",
        model,
        shoulder="panda_joint2",
        elbow="panda_joint4",
        wrist="panda_joint6",
        hand_frame="panda_hand_tcp",
        urdf_path=path,
        description="Franka Emika Panda, 7-DoF (example-robot-data panda.urdf, gripper locked)",
        home=PANDA_HOME,
    )
