"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:func:`compute_arm_state` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

The swivel angle follows :mod:`humanlike.swivel.geometry`: with S, E, W the shoulder, elbow and
wrist centres, ``u = (W - S)/|W - S|``, ``r = E - S`` and the reference ``v`` (gravity down)::

    psi = atan2(Y, X),  Y = u . (v x r),  X = v . r - (u . v)(u . r)

and ``J_psi = dpsi/dE J_E + dpsi/dW J_W`` (S is fixed on an S-R-S arm). The gradient is the one of
:func:`humanlike.swivel.geometry.swivel_gradient`, re-implemented here on scalars because the
generic version costs about 50 us per call, half of the control-cycle budget; the tests check the
two against each other and against finite differences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = ["ArmState", "ArmKinematics", "swivel_and_gradient"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def swivel_and_gradient(S, E, W, v) -> tuple[float, NDArray, NDArray, float]:
    """Psi [rad], dpsi/dE and dpsi/dW ([rad/m], shape ``(3,)`` each) and a conditioning number.

    The conditioning number is ``min(sin angle(u, r), sin angle(u, v))`` [-]: 0 where psi is
    undefined (elbow on the shoulder-wrist line, or reference parallel to it), 1 at best.
    Inputs are trusted 3-sequences (lists are fastest); ``v`` is a unit vector.
    """
    sx, sy, sz = S
    ax, ay, az = W[0] - sx, W[1] - sy, W[2] - sz
    rx, ry, rz = E[0] - sx, E[1] - sy, E[2] - sz
    vx, vy, vz = v
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lr = math.sqrt(rx * rx + ry * ry + rz * rz)
    if la < 1e-9 or lr < 1e-9:
        return 0.0, np.zeros(3), np.zeros(3), 0.0
    ux, uy, uz = ax / la, ay / la, az / la
    uv = ux * vx + uy * vy + uz * vz
    ur = ux * rx + uy * ry + uz * rz
    # v x r
    cx, cy, cz = vy * rz - vz * ry, vz * rx - vx * rz, vx * ry - vy * rx
    y = ux * cx + uy * cy + uz * cz
    x = vx * rx + vy * ry + vz * rz - uv * ur
    den = x * x + y * y
    # conditioning: sin of the angle between u and r, and between u and v
    sin_ur = math.sqrt(max(0.0, 1.0 - (ur / lr) ** 2))
    sin_uv = math.sqrt(max(0.0, 1.0 - uv * uv))
    cond = min(sin_ur, sin_uv)
    if den <= 1e-18:
        return 0.0, np.zeros(3), np.zeros(3), 0.0
    # u x v
    wx, wy, wz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    gr = np.array(
        [
            (x * wx - y * (vx - uv * ux)) / den,
            (x * wy - y * (vy - uv * uy)) / den,
            (x * wz - y * (vz - uv * uz)) / den,
        ]
    )
    gux = (x * cx - y * (-ur * vx - uv * rx)) / den
    guy = (x * cy - y * (-ur * vy - uv * ry)) / den
    guz = (x * cz - y * (-ur * vz - uv * rz)) / den
    ug = ux * gux + uy * guy + uz * guz
    gw = np.array([(gux - ux * ug) / la, (guy - uy * ug) / la, (guz - uz * ug) / la])
    psi = math.atan2(y, x)
    if psi <= -math.pi:
        psi = math.pi
    return psi, gr, gw, cond


@dataclass
class ArmState:
    """Kinematic quantities of one configuration, shared by every task of a control cycle.

    Attributes:
        q: Configuration [rad], shape ``(7,)``.
        hand_position: Hand (flange) position in the base frame [m], shape ``(3,)``.
        hand_rotation: Hand orientation in the base frame, shape ``(3, 3)``.
        hand_jacobian: Hand Jacobian, LOCAL_WORLD_ALIGNED (rows: linear [m/rad], angular
            [rad/rad]), shape ``(6, 7)``.
        psi: Swivel angle [rad] in (-pi, pi] (0 where undefined, see ``swivel_conditioning``).
        swivel_jacobian: dpsi/dq [rad/rad], shape ``(7,)``.
        swivel_conditioning: ``min(sin angle(u, r), sin angle(u, v))`` [-]; psi is undefined at
            0 and ill-conditioned near it.
        shoulder: Shoulder centre S [m], shape ``(3,)``.
        elbow: Elbow centre E [m], shape ``(3,)``.
        wrist: Wrist centre W [m], shape ``(3,)``.
    """

    q: NDArray[np.float64]
    hand_position: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]
    hand_jacobian: NDArray[np.float64]
    psi: float
    swivel_jacobian: NDArray[np.float64]
    swivel_conditioning: float
    shoulder: NDArray[np.float64]
    elbow: NDArray[np.float64]
    wrist: NDArray[np.float64]


class ArmKinematics:
    """Computes :class:`ArmState` for an :class:`~humanlike.kinematics.SRSArm` on its own data.

    Args:
        arm: The arm (an :class:`~humanlike.kinematics.SRSArm`).
        data: Pinocchio data to use; default a fresh ``arm.model.createData()`` so that the
            controller never disturbs ``arm.data``.
    """

    def __init__(self, arm, data: pin.Data | None = None) -> None:
        self.arm = arm
        self.model = arm.model
        self.data = arm.model.createData() if data is None else data
        self.hand_id = arm.frame_id(arm.hand_frame)
        self.shoulder_id = arm.frame_id("shoulder_center")
        self.elbow_id = arm.frame_id("elbow_center")
        self.wrist_id = arm.frame_id("wrist_center")
        self.reference = np.asarray(arm.swivel_reference, dtype=float)
        self._ref = self.reference.tolist()
        self.elbow_joint = self.model.frames[self.elbow_id].parentJoint
        self.wrist_joint = self.model.frames[self.wrist_id].parentJoint
        for fid in (self.elbow_id, self.wrist_id):
            if not self.model.frames[fid].placement.isIdentity():
                raise ValueError("Expected the elbow/wrist centre frames at their joint origins")
        # S is fixed in the base frame on an S-R-S arm (checked by SRSArm)
        d0 = self.model.createData()
        pin.framesForwardKinematics(self.model, d0, pin.neutral(self.model))
        self._shoulder = np.array(d0.oMf[self.shoulder_id].translation)
        self._shoulder_list = self._shoulder.tolist()

    def compute(self, q: NDArray[np.float64]) -> ArmState:
        """Fill an :class:`ArmState` at the trusted configuration ``q`` [rad], shape ``(7,)``."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        oMh = pin.updateFramePlacement(m, d, self.hand_id)
        Jh = pin.getFrameJacobian(m, d, self.hand_id, _LWA)
        E = d.oMi[self.elbow_joint].translation.copy()  # oMi[...].translation is a view
        W = d.oMi[self.wrist_joint].translation.copy()
        psi, gE, gW, cond = swivel_and_gradient(
            self._shoulder_list, E.tolist(), W.tolist(), self._ref
        )
        JE = pin.getJointJacobian(m, d, self.elbow_joint, _LWA)
        JW = pin.getJointJacobian(m, d, self.wrist_joint, _LWA)
        return ArmState(
            q=q,
            hand_position=oMh.translation,
            hand_rotation=oMh.rotation,
            hand_jacobian=Jh,
            psi=psi,
            swivel_jacobian=gE @ JE[:3] + gW @ JW[:3],
            swivel_conditioning=cond,
            shoulder=self._shoulder,
            elbow=E,
            wrist=W,
        )
