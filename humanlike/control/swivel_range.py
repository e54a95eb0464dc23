"""The swivel angles reachable within the joint ranges: psi_hat projected before the swivel task.

A human psi_hat can lie where the robot's joints cannot follow: the same hand pose at that psi
needs a joint beyond its range. The swivel task would then pull the elbow until the hand path
carries a joint onto its limit, and the arm has to reconfigure at its velocity and
acceleration limits with the hand off its path (the upright LWR4 in teleop, seed 1: the hand
185 mm off for about a second). :class:`SwivelRange` instead moves psi_hat to the nearest swivel
angle that the arm can reach without leaving its branch and with every joint ``margin`` [rad]
inside its range, at the current target hand pose.

**The scan.** From the reference configuration ``q_ref`` (its psi is ``psi_0``), the
closed-form IK of the target hand pose is solved at ``psi_0 + k step`` toward psi_hat,
``k = 1, 2, ...``, each seeded by the previous solution, in joint ranges shrunk by ``margin``.
The scan stops at the first angle with no solution there, or whose solution jumps by more than
:data:`BRANCH_JUMP` on some joint even after :data:`REFINE` halvings of the step (another IK
branch: the arm cannot get there continuously), or :data:`BEYOND` past psi_hat (psi_hat moves
on until the next scan). The last angle that passed bounds the target: a psi_hat beyond it, on
the scanned side of ``psi_0``, becomes that angle; one within it passes unchanged. The scan runs
every ``every`` calls and its result is reused between them. One scan is about
``(|psi_hat - psi_0| + 0.5 rad) / step`` closed-form IKs of ~30 us each (more near a wrist or
shoulder alignment): 0.5 ms for a psi_hat 1.2 rad away at 0.1 rad steps, 0.15 ms where the arm
follows psi_hat; every 100 ms at the defaults. Where ``q_ref`` itself is inside the margin, or
psi is undefined there (a stretched elbow), no scan can start and psi_hat passes unchanged until
the next scan.

Only arms with a closed-form IK (:class:`~humanlike.kinematics.SRSArm`: the LWR4 and the human
arm models) have one; on the others (the Panda, a user's URDF arm) the numeric IK would cost
milliseconds per angle, and psi_hat is used as given.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from humanlike.control._bounds import check_count, check_number
from humanlike.exceptions import HumanlikeError, InvalidInputError
from humanlike.kinematics.srs_ik import solve_srs_ik
from humanlike.swivel.angles import wrap_scalar as _wrap

__all__ = ["BEYOND", "BRANCH_JUMP", "REFINE", "SwivelRange"]

BRANCH_JUMP = 0.5
"""[rad] A scan step whose IK solution moves some joint by more than this left the branch."""

REFINE = 4
"""Halvings of a scan step whose solution jumped, before the jump counts as another branch:
near a wrist or shoulder alignment (joint 6 near 0 on the LWR4) the joints beside it turn fast
with psi, and a 0.1 rad step can move them by more than :data:`BRANCH_JUMP` on the branch."""

BEYOND = 0.5
"""[rad] How far the scan goes past psi_hat: psi_hat moves on between scans, and a bound at
the old psi_hat would hold it back."""


class SwivelRange:
    """Projects psi_hat onto the swivel interval reachable within the joint ranges (see module).

    Args:
        arm: An arm with a closed-form IK (``arm.has_closed_form_ik``, its ``geometry``).
        margin: Kept inside every joint range [rad], ``0 <= margin`` and below half the
            smallest range.
        step: Scan resolution [rad], > 0.
        every: Calls between scans, >= 1 (the first call always scans).

    Raises:
        InvalidInputError: An arm without closed-form IK, or a margin, step or every out of
            range (the message names it).
    """

    def __init__(self, arm, margin: float, step: float, every: int) -> None:
        if not getattr(arm, "has_closed_form_ik", False):
            raise InvalidInputError(
                f"Expected an arm with a closed-form IK (an SRSArm) for SwivelRange, got "
                f"{type(arm).__name__} {getattr(arm, 'name', '')!r}"
            )
        g = arm.geometry
        half = float(np.min(g.upper - g.lower)) / 2.0
        margin = check_number(margin, "swivel range margin", "[rad]", low=0.0)
        if not margin < half:
            raise InvalidInputError(
                f"Expected a swivel range margin in [0, {half:.4g}) [rad] (half the smallest "
                f"joint range of {arm.name!r}), got {margin!r}"
            )
        self.arm = arm
        self.margin = margin
        self.step = check_number(step, "swivel range step", "[rad]", low=0.0, strict=True)
        self.every = check_count(every, "swivel range every (cycles)")
        self.geometry = replace(g, lower=g.lower + margin, upper=g.upper - margin)
        self.reset()

    def reset(self) -> None:
        """Forget the last scan (the next call scans)."""
        self._calls = 0
        self._scan: tuple[float, float, float] | None = None  # (psi_0, side, reach)

    def bounds(self) -> tuple[float, float, float] | None:
        """The last scan: ``(psi_0 [rad], side (+1/-1), reach [rad])``: from ``psi_0`` toward
        ``side`` the arm reaches ``reach`` within the margin; None before a scan or where
        ``q_ref`` was inside the margin.
        """
        return self._scan

    def scan(
        self, q_ref: NDArray[np.float64], p: NDArray[np.float64], R: NDArray[np.float64],
        psi_hat: float,
    ) -> None:  # fmt: skip
        """Scan from ``q_ref`` [rad] (7,) toward ``psi_hat`` [rad] at the hand pose ``(p [m],
        R)`` (base frame); inputs are trusted (the controller's).
        """
        geo = self.geometry
        self._scan = None
        if np.any(q_ref < geo.lower) or np.any(q_ref > geo.upper):
            return
        try:
            psi0 = self.arm.swivel(q_ref)
        except HumanlikeError:  # a stretched elbow: psi undefined, nothing to scan from
            return
        d = _wrap(psi_hat - psi0)
        side = 1.0 if d >= 0.0 else -1.0
        reach, seed = 0.0, q_ref
        far = min(abs(d) + BEYOND, math.pi)
        while reach < far:
            h = min(self.step, far - reach)
            q: NDArray[np.float64] | None = None
            for _ in range(REFINE + 1):
                try:
                    sol = solve_srs_ik(geo, R, p, psi0 + side * (reach + h), seed)
                except HumanlikeError:  # beyond reach, past the ranges, undefined psi
                    break
                if float(np.max(np.abs(sol - seed))) <= BRANCH_JUMP:
                    q = sol
                    break
                h *= 0.5  # a fast but continuous motion shrinks with the step; a branch does not
            if q is None:
                break
            reach, seed = reach + h, q
        self._scan = (psi0, side, reach)

    def project(
        self, q_ref: NDArray[np.float64], p: NDArray[np.float64], R: NDArray[np.float64],
        psi_hat: float,
    ) -> float:  # fmt: skip
        """``psi_hat`` [rad] moved into the reachable interval (wrapped to (-pi, pi]); scans
        first on every ``every``-th call (see the module docstring).
        """
        if self._calls % self.every == 0:
            self.scan(q_ref, p, R, psi_hat)
        self._calls += 1
        if self._scan is None:
            return _wrap(psi_hat)
        psi0, side, reach = self._scan
        if _wrap(psi_hat - psi0) * side > reach:
            return _wrap(psi0 + side * reach)
        return _wrap(psi_hat)
