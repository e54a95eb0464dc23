"""``Arm``: any 7-DoF serial arm with named shoulder, elbow and wrist points and its swivel angle.

The controller needs only frame Jacobians and three points: the shoulder S, the elbow E and the
wrist W. Each point is fixed on one link (the *parent joint* of the point) at an offset in that
joint's frame. psi is the swivel angle of S, E, W (:mod:`humanlike.swivel.geometry`) and its
Jacobian follows by the chain rule through the three points. Nothing here assumes that joints
1-3 meet at S or 5-7 at W: that is the S-R-S special case (:class:`~humanlike.kinematics.SRSArm`),
which adds closed-form inverse kinematics. :meth:`Arm.ik` is a numeric (damped least-squares)
solver for any arm.

Where the distances |E - S| and |W - E| are constant (the points chosen on joint axes that meet
them, as on an S-R-S arm or on the Panda with the points of ``robots/panda/README.md``),
``upper_arm_length`` and ``forearm_length`` are the arm's segment lengths; otherwise they are the
distances at ``home``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_pose, check_scalar, check_vector
from humanlike._jit import kernel
from humanlike.exceptions import (
    DegenerateGeometryError,
    IKError,
    InvalidInputError,
    RobotModelError,
)
from humanlike.kinematics.robot import Robot
from humanlike.swivel.geometry import (
    DEFAULT_TOL,
    DOWN,
    check_swivel_conditioning,
    raise_if_degenerate,
    swivel_code_kernel,
    swivel_gradient_kernel,
)

__all__ = ["Arm", "ArmFrames", "PointSpec", "as_pose", "swivel_jacobian_kernel"]

PointSpec = str | tuple[str, Sequence[float]]
"""A named arm point: a joint or frame name (the point at its origin), or ``(name, offset)``
with ``offset`` [m], shape ``(3,)``, in that joint's or frame's axes."""

POINT_FRAMES = ("shoulder_center", "elbow_center", "wrist_center")
"""Names of the operational frames that an :class:`Arm` adds at S, E and W."""

_SEED_MARGIN = 2.0 * np.pi  # a seed may lie this far outside a finite joint range [rad]
_SEED_MAX = 1e6  # |seed| bound of a joint without finite limits [rad]


def as_pose(hand_pose: pin.SE3 | ArrayLike, name: str = "hand_pose"):
    """Validate a hand pose and return ``(R, p)``: rotation ``(3, 3)`` and position [m] ``(3,)``.

    Accepts a ``pinocchio.SE3`` or a homogeneous 4x4 matrix whose rotation block is a rotation
    and whose bottom row is ``(0, 0, 0, 1)`` (to 1e-9).

    Raises:
        InvalidInputError: Wrong type or shape, non-finite entries, a non-rotation block
            (:func:`humanlike._checks.check_pose`), or another bottom row:
            ``Expected the bottom row of hand_pose to be (0, 0, 0, 1), got [1. 0. 0. 1.]``.
    """
    return check_pose(hand_pose, name)


class ArmFrames(NamedTuple):
    """Names of the operational frames of an arm (frames of ``Arm.model``)."""

    shoulder: str
    elbow: str
    wrist: str
    hand: str


@kernel
def swivel_jacobian_kernel(J, shoulder, elbow, wrist, reference, n_s, n_e, n_w, jac):
    """psi, its conditioning and J_psi = d psi / d q (into ``jac``, ``(nv,)``) of a 7-DoF arm.

    ``J`` (6, nv) are pinocchio's world-frame joint Jacobians of a serial chain
    (``computeJointJacobians``: the velocity of the point at the root origin, then omega). A point
    ``x`` carried by joint ``j`` moves with ``v_k + omega_k x x`` for the joints ``k <= j``, so
    ``g . xdot = [g, x x g] . J[:, k]``: the first ``n_s`` columns move S, the first ``n_e`` E and
    the first ``n_w`` W (``n_s = 0`` for a shoulder fixed in the base). psi depends on the
    differences only, so its gradient in S is ``-(g_E + g_W)``. Returns ``(psi, conditioning)``;
    psi and ``jac`` are 0 where the conditioning is 0 (see
    :func:`~humanlike.swivel.geometry.swivel_gradient_kernel`).
    """
    gE = np.empty(3)
    gW = np.empty(3)
    psi, cond = swivel_gradient_kernel(shoulder, elbow, wrist, reference, gE, gW)
    S, E, W = shoulder, elbow, wrist
    gS0 = -(gE[0] + gW[0])
    gS1 = -(gE[1] + gW[1])
    gS2 = -(gE[2] + gW[2])
    cW0 = W[1] * gW[2] - W[2] * gW[1]
    cW1 = W[2] * gW[0] - W[0] * gW[2]
    cW2 = W[0] * gW[1] - W[1] * gW[0]
    cE0 = E[1] * gE[2] - E[2] * gE[1]
    cE1 = E[2] * gE[0] - E[0] * gE[2]
    cE2 = E[0] * gE[1] - E[1] * gE[0]
    cS0 = S[1] * gS2 - S[2] * gS1
    cS1 = S[2] * gS0 - S[0] * gS2
    cS2 = S[0] * gS1 - S[1] * gS0
    for j in range(J.shape[1]):
        a = 0.0
        if j < n_w:
            a += gW[0] * J[0, j] + gW[1] * J[1, j] + gW[2] * J[2, j]
            a += cW0 * J[3, j] + cW1 * J[4, j] + cW2 * J[5, j]
        if j < n_e:
            a += gE[0] * J[0, j] + gE[1] * J[1, j] + gE[2] * J[2, j]
            a += cE0 * J[3, j] + cE1 * J[4, j] + cE2 * J[5, j]
        if j < n_s:
            a += gS0 * J[0, j] + gS1 * J[1, j] + gS2 * J[2, j]
            a += cS0 * J[3, j] + cS1 * J[4, j] + cS2 * J[5, j]
        jac[j] = a
    return psi, cond


@kernel
def _points_swivel_kernel(J, placements, ints, reference, jac):
    """Psi and its conditioning of the points that ``placements`` holds; J_psi into ``jac``.

    ``placements`` (n, 12): pinocchio placements, one row each, the rotation column-major (9)
    then the translation (3) (:func:`placements_view`); ``ints``: the rows of S, E, W, then
    ``n_s, n_e, n_w`` (:func:`swivel_jacobian_kernel`).
    """
    S = placements[ints[0], 9:]
    E = placements[ints[1], 9:]
    W = placements[ints[2], 9:]
    return swivel_jacobian_kernel(J, S, E, W, reference, ints[3], ints[4], ints[5], jac)


@kernel
def _points_swivel_only_kernel(placements, ints, reference, tol):
    """Psi and its :func:`~humanlike.swivel.geometry.degeneracy_code` of the points that
    ``placements`` holds (laid out and indexed as in :func:`_points_swivel_kernel`).
    """
    S = placements[ints[0], 9:]
    E = placements[ints[1], 9:]
    W = placements[ints[2], 9:]
    return swivel_code_kernel(S, E, W, reference, tol)


@kernel
def _first_seed_outside(q, lower, upper, margin, big) -> int:
    """Index of the first ``q[i]`` outside ``[lower[i] - margin, upper[i] + margin]`` (a limit
    that is not finite: ``-big`` or ``big``), -1 where there is none.
    """
    for i in range(q.shape[0]):
        lo = lower[i] - margin if math.isfinite(lower[i]) else -big
        hi = upper[i] + margin if math.isfinite(upper[i]) else big
        if q[i] < lo or q[i] > hi:
            return i
    return -1


def placements_view(placements) -> NDArray[np.float64] | None:
    """A live view ``(n, 12)`` of pinocchio's ``data.oMi`` or ``data.oMf`` (passed as
    ``placements``): per placement the rotation column-major (9), then the translation (3) [m];
    None where this pinocchio build lays them out otherwise. Shared with
    :class:`humanlike.control.kinematics.ArmKinematics` (the control loop's ``oMi``).

    Pinocchio keeps each as one contiguous vector of SE3 (12 doubles each, evenly spaced),
    allocated once with the data, so one strided view follows every ``forwardKinematics``,
    ``computeJointJacobians`` or ``updateFramePlacements`` on that data. The view does not keep
    the data alive: hold both. The layout is checked here (addresses and strides), and the view
    compared with the placements held now (nothing is changed).
    """
    n = len(placements)
    rot = [placements[j].rotation for j in range(n)]
    addr = [r.__array_interface__["data"][0] for r in rot]
    step = addr[1] - addr[0] if n > 1 else 96
    trans_at = placements[0].translation.__array_interface__["data"][0] - addr[0]
    layout_ok = (
        all(a1 - a0 == step for a0, a1 in zip(addr, addr[1:], strict=False))
        and rot[0].strides == (8, 24)
        and trans_at == 72
        and step % 8 == 0
        and step >= 96
    )
    if not layout_ok:
        return None
    view = np.lib.stride_tricks.as_strided(rot[0], shape=(n, 12), strides=(step, 8))
    same = all(
        np.array_equal(view[j, :9].reshape(3, 3, order="F"), placements[j].rotation)
        and np.array_equal(view[j, 9:], placements[j].translation)
        for j in range(n)
    )
    return view if same else None


def copied_placements(placements) -> NDArray[np.float64]:
    """The placements laid out as :func:`placements_view`, copied (the fallback)."""
    out = np.empty((len(placements), 12))
    for j in range(out.shape[0]):
        out[j, :9] = placements[j].rotation.ravel(order="F")
        out[j, 9:] = placements[j].translation
    return out


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


class Arm(Robot):
    """A 7-DoF serial arm: 7 one-DoF joints in a chain, a hand frame on the last link, and the
    shoulder, elbow and wrist points that define its swivel angle.

    Frames ``shoulder_center``, ``elbow_center``, ``wrist_center`` (added at the three points)
    and ``hand_frame`` are frames of ``model``. All positions are in the model's root frame [m].

    Args:
        name: Registry name.
        model: ``pinocchio.Model`` of the arm alone (lock grippers and other branches first).
        shoulder: S, a :data:`PointSpec` (joint or frame name, optionally with an offset [m]).
        elbow: E, a :data:`PointSpec`.
        wrist: W, a :data:`PointSpec`.
        hand_frame: Name of the frame the hand task controls; it must move with joint 7.
        urdf_path: The URDF it came from.
        description: One line for :func:`humanlike.robot_info`.
        swivel_reference: Unit vector defining psi = 0 (default gravity down, ``(0, 0, -1)``).
        home: A configuration [rad], shape ``(7,)``, inside the limits where psi is defined
            (the start of the controller scenarios); default the middle of the joint ranges.

    Attributes:
        frames: :class:`ArmFrames`, the names of the shoulder, elbow, wrist and hand frames.
        hand_frame: Name of the hand frame.
        swivel_reference: Unit reference vector of psi.
        home: Home configuration [rad], shape ``(7,)``.
        point_joints: Parent joint index of S, E, W (pinocchio joint ids).
        point_offsets: Offsets of S, E, W in their parent joint frames [m], shape ``(3, 3)``
            (read-only).
        point_columns: Number of leading velocity columns that move S, E, W (0 for S: a shoulder
            fixed in the base).

    Raises:
        RobotModelError: Not a serial chain of 7 one-DoF joints, a hand frame not on the last
            link, points out of chain order, unknown names, or segments of zero length.
    """

    has_closed_form_ik = False
    """Whether :meth:`ik` is closed-form (S-R-S arms) rather than numeric."""

    def __init__(
        self,
        name: str,
        model: pin.Model,
        *,
        shoulder: PointSpec,
        elbow: PointSpec,
        wrist: PointSpec,
        hand_frame: str,
        urdf_path: Path | None = None,
        description: str = "",
        swivel_reference: ArrayLike = DOWN,
        home: ArrayLike | None = None,
    ) -> None:
        _check_serial_chain(name, model)
        specs = (shoulder, elbow, wrist)
        resolved = [
            _resolve_point(name, model, s, role)
            for s, role in zip(specs, POINT_FRAMES, strict=True)
        ]
        joints = [j for j, _ in resolved]
        if not joints[0] <= joints[1] <= joints[2]:
            names = [str(model.names[j]) for j in joints]
            raise RobotModelError(
                f"{name}: expected shoulder, elbow and wrist on joints in chain order, got "
                f"joints {names} for (shoulder, elbow, wrist)"
            )
        for frame_name, (jid, offset) in zip(POINT_FRAMES, resolved, strict=True):
            if not model.existFrame(frame_name):
                model.addFrame(
                    pin.Frame(
                        frame_name,
                        jid,
                        _joint_frame(model, jid),
                        pin.SE3(np.eye(3), offset),
                        pin.FrameType.OP_FRAME,
                    )
                )
        if not model.existFrame(hand_frame):
            names = [f.name for f in model.frames]
            raise RobotModelError(f"{name}: hand frame {hand_frame!r} not in the model {names}")
        hand_joint = model.frames[model.getFrameId(hand_frame)].parentJoint
        if hand_joint != model.njoints - 1:
            raise RobotModelError(
                f"{name}: expected the hand frame {hand_frame!r} on the last link (joint "
                f"{model.names[model.njoints - 1]!r}), got a frame on joint "
                f"{model.names[hand_joint]!r}"
            )
        super().__init__(name, model, urdf_path, description)
        self.hand_frame = hand_frame
        self.frames = ArmFrames(*POINT_FRAMES, hand_frame)
        self._hand_id = self.frame_id(hand_frame)
        self.point_joints = tuple(joints)
        self.point_offsets = np.array([off for _, off in resolved], dtype=float)
        self.point_offsets.setflags(write=False)  # fixed: the points are read as set here
        cols = [int(model.joints[j].idx_v) + 1 for j in joints]
        if self._shoulder_is_fixed():
            cols[0] = 0
        self.point_columns = tuple(cols)
        self._point_source, rows = self._point_rows()
        self._point_ints = np.array([*rows, *cols], dtype=np.int64)  # the kernel's ids
        self._point_rows_sew = self._point_ints[:3]
        self._views: tuple[pin.Data, NDArray[np.float64] | None] | None = None
        ref = check_vector(swivel_reference, 3, "swivel_reference", owner=name)
        if not np.linalg.norm(ref) > 1e-12:
            raise InvalidInputError(
                f"Expected swivel_reference to be a non-zero vector for {name}, got {ref}"
            )
        self.swivel_reference = ref / np.linalg.norm(ref)
        mid = 0.5 * (self.lower + self.upper)
        self.home = mid if home is None else self.check_q(home, "home")
        if not self.within_limits(self.home):
            raise RobotModelError(
                f"{name}: expected a home configuration within the joint limits "
                f"[{self.lower}, {self.upper}], got {self.home}"
            )
        S, E, W = self.centres(self.home)
        self._lengths = (float(np.linalg.norm(E - S)), float(np.linalg.norm(W - E)))
        self._shoulder0 = S
        if min(self._lengths) < 1e-6:
            raise RobotModelError(
                f"{name}: expected an upper arm and a forearm of non-zero length, got "
                f"|E - S| = {self._lengths[0]:.3g} m, |W - E| = {self._lengths[1]:.3g} m"
            )
        self._wrist_in_hand, self._wrist_off_axis = self._last_axis_point(W)

    def _last_axis_point(self, W: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        """The point of the last joint's axis nearest W (fixed in the hand frame), in the hand
        frame [m], and its distance from W [m] (0 where W lies on that axis, as on S-R-S arms).
        """
        m, d = self.model, self.data
        J = pin.computeJointJacobians(m, d, self.home)
        w, v = np.array(J[3:, -1]), np.array(J[:3, -1])
        oMh = pin.updateFramePlacement(m, d, self._hand_id)
        if w @ w < 1e-12:  # a prismatic last joint: the hand origin
            x = np.array(oMh.translation)
        else:
            c = np.cross(w, v) / (w @ w)  # a point of the axis (v = -w x c at the root origin)
            x = c + w * ((W - c) @ w) / (w @ w)
        return np.array(oMh.actInv(x)), float(np.linalg.norm(x - W))

    def _point_rows(self) -> tuple[str, list[int]]:
        """Where :meth:`_points` reads S, E, W: ``("joints", joint ids)`` where every offset is
        zero (the points are joint origins), ``("frames", frame ids)`` where the points' frames
        are the arm's own (the placement pinocchio gives each is ``oMi[j].act(offset)``,
        bit for bit), else ``("act", [0, 1, 2])`` (the frames were in the model already,
        elsewhere: the placements are computed per call).
        """
        joints = list(self.point_joints)
        if not np.any(self.point_offsets):
            return "joints", joints
        ids = [self.frame_id(f) for f in POINT_FRAMES]
        for fid, jid, off in zip(ids, joints, self.point_offsets, strict=True):
            f = self.model.frames[fid]
            placed = np.array_equal(f.placement.rotation, np.eye(3)) and np.array_equal(
                f.placement.translation, off
            )
            if f.parentJoint != jid or not placed:
                return "act", [0, 1, 2]
        return "frames", ids

    def _shoulder_is_fixed(self) -> bool:
        """Whether S keeps its place in the base frame for every configuration (sampled)."""
        m = self.model
        d = m.createData()
        rng = np.random.default_rng(0)
        jid, off = self.point_joints[0], self.point_offsets[0]
        for q in [pin.neutral(m), *rng.uniform(self.lower, self.upper, (4, m.nq))]:
            J = pin.computeJointJacobians(m, d, q)
            x = d.oMi[jid].act(off)
            n = int(m.joints[jid].idx_v) + 1
            for k in range(n):
                if np.linalg.norm(J[:3, k] + np.cross(J[3:, k], x)) > 1e-10:
                    return False
        return True

    # ------------------------------------------------------------------ geometry
    @property
    def upper_arm_length(self) -> float:
        """Shoulder-to-elbow distance |E - S| [m] at ``home``."""
        return self._lengths[0]

    @property
    def forearm_length(self) -> float:
        """Elbow-to-wrist distance |W - E| [m] at ``home``."""
        return self._lengths[1]

    @property
    def wrist_in_hand(self) -> NDArray[np.float64]:
        """The point of the last joint's axis nearest W, in the hand frame [m], shape ``(3,)``.

        It is fixed in the hand frame for every configuration (W itself on an S-R-S arm; on the
        Panda the origin of joint 7, 0.088 m from W), so ``p + R @ wrist_in_hand`` is the wrist
        that a hand pose ``(p, R)`` asks for.
        """
        return self._wrist_in_hand.copy()

    @property
    def reach(self) -> float:
        """Upper bound of the distance from S to :attr:`wrist_in_hand` [m]:
        ``upper_arm_length + forearm_length`` plus that point's distance from W (a true bound
        where the segment lengths are constant, as on S-R-S arms and the Panda).
        """
        return self._lengths[0] + self._lengths[1] + self._wrist_off_axis

    @property
    def shoulder(self) -> NDArray[np.float64]:
        """Shoulder point S [m], shape ``(3,)``, at ``home`` (fixed in the base on most arms)."""
        return self._shoulder0.copy()

    # ------------------------------------------------------------------ kinematics
    def _placements(self) -> NDArray[np.float64]:
        """The placements of S, E, W's rows (:meth:`_point_rows`) in ``self.data``, laid out
        as :func:`placements_view`, after forward kinematics on it (frames updated here).
        """
        d = self.data
        if self._point_source == "frames":
            pin.updateFramePlacements(self.model, d)
            table = d.oMf
        elif self._point_source == "joints":
            table = d.oMi
        else:
            out = np.zeros((3, 12))
            pairs = zip(self.point_joints, self.point_offsets, strict=True)
            for r, (j, off) in enumerate(pairs):
                out[r, 9:] = d.oMi[j].act(off)
            return out
        views = self._views
        if views is None or views[0] is not d:  # first use, or another data assigned
            views = self._views = (d, placements_view(table))
        return copied_placements(table) if views[1] is None else views[1]

    def _points(self) -> tuple[NDArray, NDArray, NDArray]:
        """S, E, W [m] (fresh arrays) after forward kinematics on ``self.data``."""
        S, E, W = self._placements()[self._point_rows_sew, 9:]  # a fresh (3, 3) array
        return S, E, W

    def centres(self, q: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Shoulder, elbow and wrist points S, E, W [m] (each shape ``(3,)``) at ``q``."""
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        return self._points()

    def fk(self, q: ArrayLike) -> pin.SE3:
        """Hand placement in the root frame at ``q`` [rad]."""
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, self._hand_id))

    def swivel(self, q: ArrayLike) -> float:
        """Swivel angle psi [rad] in (-pi, pi] at configuration ``q`` [rad], shape ``(7,)``.

        Raises:
            DegenerateGeometryError: Elbow on the shoulder-wrist line, or reference parallel
                to S-W.
        """
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        psi, code = _points_swivel_only_kernel(
            self._placements(), self._point_ints, self.swivel_reference, DEFAULT_TOL
        )
        raise_if_degenerate(code)
        return float(psi)

    def swivel_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """D psi / d q [rad/rad], shape ``(7,)``, analytic (chain rule through S, E, W).

        Raises:
            DegenerateGeometryError: psi is undefined at ``q``.
        """
        return self.swivel_and_jacobian(self.check_q(q))[1]

    def swivel_and_jacobian(self, q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Psi [rad] and d psi / d q (shape ``(7,)``) in one pass; ``q`` is trusted.

        Raises:
            DegenerateGeometryError: psi is undefined at ``q``.
        """
        m = self.model
        J = pin.computeJointJacobians(m, self.data, q)  # (6, 7): [v at the root origin; omega]
        jac = np.empty(m.nv)
        psi, cond = _points_swivel_kernel(
            J, self._placements(), self._point_ints, self.swivel_reference, jac
        )
        check_swivel_conditioning(cond)
        return float(psi), jac

    # ------------------------------------------------------------------ inverse kinematics
    def check_seed(self, q_seed: ArrayLike, name: str = "q_seed") -> NDArray[np.float64]:
        """Validate an IK start configuration: shape ``(7,)``, finite, near the joint ranges.

        A seed picks a branch or starts an iteration; one more than 2 pi outside a joint's range
        (or above 1e6 rad on a joint without limits) means nothing and would overflow the
        branch distances.

        Raises:
            InvalidInputError: Not a configuration (:meth:`check_q`), or
                ``Expected q_seed within the joint ranges widened by 2 pi [rad] for kuka_lwr4,
                got joint 1 = 1e+200``.
        """
        q = self.check_q(q_seed, name)
        i = _first_seed_outside(q, self.lower, self.upper, _SEED_MARGIN, _SEED_MAX)
        if i >= 0:
            raise InvalidInputError(
                f"Expected {name} within the joint ranges widened by 2 pi [rad] for "
                f"{self.name}, got joint {i + 1} = {q[i]:.6g}"
            )
        return q

    def ik(
        self,
        hand_pose: pin.SE3 | ArrayLike,
        psi: float,
        q_seed: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Numeric inverse kinematics for a hand pose and a swivel angle.

        Damped least squares (Levenberg-Marquardt, damping 1e-6) on the 7 equations hand pose
        (6, ``log6`` of the pose error) and psi (1), projected onto the joint limits after every
        step, from ``q_seed``, then from ``home``, the middle of the ranges and 8 configurations
        drawn within the limits (fixed seed: the result is deterministic). The first start that
        converges to 1e-9 (in [m] and [rad]) within 200 iterations wins.

        Args:
            hand_pose: Target hand pose in the root frame: ``pinocchio.SE3`` or 4x4.
            psi: Swivel angle [rad].
            q_seed: First start configuration [rad], shape ``(7,)``; default ``home``.

        Returns:
            q [rad], shape ``(7,)``, within the joint limits.

        Raises:
            InvalidInputError: Malformed pose, psi or seed.
            IKError: No start converged; the message gives the smallest residual reached.
        """
        R, p = as_pose(hand_pose, "hand_pose")
        psi = check_scalar(psi, "psi", "[rad]")
        seeds = [] if q_seed is None else [self.check_seed(q_seed)]
        rng = np.random.default_rng(0)
        seeds += [self.home, 0.5 * (self.lower + self.upper)]
        seeds += list(rng.uniform(self.lower, self.upper, (8, self.nq)))
        target = pin.SE3(R, p)
        best = np.inf
        with np.errstate(over="ignore", invalid="ignore"):  # a far target: IKError below
            for q0 in seeds:
                q, res = self._solve_numeric(target, psi, np.clip(q0, self.lower, self.upper))
                if res < 1e-9:
                    return q
                best = min(best, res)
        raise IKError(
            f"{self.name}: expected numeric IK to reach the hand pose (p = {np.round(p, 4)} m) "
            f"with psi = {psi:.4f} rad within the joint limits, got a smallest residual of "
            f"{best:.3g} from {len(seeds)} starts; the pose may be out of reach or need a psi "
            "that the limits forbid"
        )

    def _solve_numeric(self, target: pin.SE3, psi_t: float, q: NDArray[np.float64]):
        m, d = self.model, self.data
        fid = self._hand_id
        F = np.empty(7)
        Jf = np.empty((7, 7))
        res = np.inf
        for _ in range(200):
            try:
                psi, jpsi = self.swivel_and_jacobian(q)
            except DegenerateGeometryError:
                return q, np.inf
            pin.updateFramePlacement(m, d, fid)
            iMd = d.oMf[fid].actInv(target)
            F[:6] = pin.log6(iMd).vector
            F[6] = _wrap(psi_t - psi)
            res = float(np.max(np.abs(F)))
            if res < 1e-9:
                return q, res
            Jh = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL)
            Jf[:6] = pin.Jlog6(iMd.inverse()) @ Jh
            Jf[6] = jpsi
            dq = Jf.T @ np.linalg.solve(Jf @ Jf.T + 1e-6 * np.eye(7), F)
            q = np.clip(q + dq, self.lower, self.upper)
        return q, res

    def ik_all(self, hand_pose: pin.SE3 | ArrayLike, psi: float) -> list[NDArray[np.float64]]:
        """Every closed-form IK branch: only S-R-S arms have them.

        Raises:
            IKError: Always, on an arm without closed-form IK (use :meth:`ik`).
        """
        raise IKError(
            f"{self.name}: expected an S-R-S arm for closed-form IK branches, got "
            f"{type(self).__name__} (no closed form); use ik() for a numeric solution"
        )


def _check_serial_chain(name: str, model: pin.Model) -> None:
    joints = list(model.names)[1:]
    idx = range(1, model.njoints)
    one_dof = all(model.joints[i].nq == 1 and model.joints[i].nv == 1 for i in idx)
    serial = all(model.parents[i] == i - 1 for i in idx)
    if model.nq != 7 or model.nv != 7 or model.njoints != 8 or not one_dof or not serial:
        raise RobotModelError(
            f"{name}: expected a 7-DoF arm (a serial chain of 7 one-DoF joints), got nq = "
            f"{model.nq}, nv = {model.nv}, joints {joints}" + ("" if serial else " (branched)")
        )


def _joint_frame(model: pin.Model, jid: int) -> int:
    """Index of the frame of joint ``jid`` (the parent frame of a frame added on it)."""
    return int(model.getFrameId(str(model.names[jid]), pin.FrameType.JOINT))


def _resolve_point(
    name: str, model: pin.Model, spec: PointSpec, role: str
) -> tuple[int, NDArray[np.float64]]:
    """``(parent joint id, offset [m] in that joint's frame)`` of a :data:`PointSpec`."""
    if isinstance(spec, str):
        ref, offset = spec, np.zeros(3)
    else:
        if not isinstance(spec, (tuple, list)) or len(spec) != 2:
            raise RobotModelError(
                f"{name}: expected {role} as a name or (name, offset), got {spec!r}"
            )
        ref = spec[0]
        offset = check_vector(spec[1], 3, f"{role} offset", "[m]")
    if not isinstance(ref, str):
        raise RobotModelError(f"{name}: expected {role} named by a string, got {ref!r}")
    if model.existJointName(ref):
        return int(model.getJointId(ref)), np.array(offset, dtype=float)
    if model.existFrame(ref):
        f = model.frames[model.getFrameId(ref)]
        return int(f.parentJoint), np.array(f.placement.act(offset), dtype=float)
    joints = list(model.names)[1:]
    frames = [f.name for f in model.frames]
    raise RobotModelError(
        f"{name}: {role} point {ref!r} is neither a joint {joints} nor a frame {frames}"
    )
