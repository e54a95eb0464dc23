"""The embedded default data: synthetic demonstrations of five everyday tasks (SYNTHETIC).

Nobody recorded these: they are generated, deterministically under a seed, by the parametric
human arm (:func:`humanlike.kinematics.load_human_arm`) and a documented human-like elbow law. They
stand in for the paper's five Kinect V2 trajectories (> 2000 samples each), which are not public.

**Tasks** (one per trajectory, each by a different synthetic subject): ``reach`` (reach to shelf
targets and back), ``wipe`` (circles on a table, palm down), ``pick_place`` (grasp on the table,
lift, carry, put down), ``drink`` (cup from the table to the mouth, tilt, back) and ``pour``
(hold a jug over a glass and pronate to pour). Hand paths are minimum-jerk segments between
random waypoints (Flash & Hogan 1985), at 30 Hz.

**Elbow law.** For every hand pose the elbow takes the swivel angle ``psi* + psi_offset``, where
``psi*`` minimises

``J(psi) = w_h * elbow height / L1                               (potential energy)
+ w_w * (1 - f . a)                                               (wrist deviation)
+ w_p * ((phi - phi0) / (pi / 2))^2                               (forearm-rotation comfort)
+ w_t * (elbow inside the torso)^2 + w_b * (elbow behind the back)^2  (joint-range comfort)
+ w_s * (1 - cos(psi - psi_prev))                                 (smoothness)``

with ``f`` the forearm direction, ``a`` the wrist-to-fingers direction and ``phi`` the forearm
rotation needed to bring the thumb where the task wants it. It is minimised on a 5-degree grid
refined by a parabola, and the result is solved through the arm's analytic IK
(:meth:`SRSArm.ik`) every ``IK_STRIDE`` samples: where the optimum violates a joint limit the
cheapest feasible angle among the 12 cheapest of the grid is used (none found: the optimum is
kept) and the correction is interpolated in between.

**Calibrated on real people.** The default weights (:class:`SubjectParams`) are those of
:class:`humanlike.datasets.prior.ComfortPrior` fitted by inverse optimisation to all 481 ue_adl
recordings (12 adults, 4 daily activities, both arms; the data README of ``../shared/data``)::

    python examples/prior_ue_adl.py --calibrate     # ~15 s; constants rounded to 4 digits

What the real arms said: the elbow stays as low as it can, pulled towards keeping the forearm in
line with the hand (``w_wrist`` 0.34), turned out by a constant 0.48 rad (``psi_offset``); the
forearm-rotation term is nearly off (``w_pronation`` 0.017, so ``phi0`` hardly matters) and so are
the joint-range terms (``w_torso`` 0.15, ``w_back`` 0.002: the weight decay of the fit switches
off what the data does not ask for). How far from real people the law stays, measured by
``python examples/prior_ue_adl.py`` (the same fit, leave-one-subject-out, well-conditioned
frames of both arms): 0.185 rad RMS on people it did not see, against 0.228 for the training
mean of the same folds; 0.175 rad in sample. The smoothness weight and the noise were not
calibrated (the real recordings are Vicon, not Kinect). Before this calibration the weights were
chosen by hand (``humanlike.datasets.prior.HAND_CHOSEN``) and the law was 0.45 rad off real people
(in sample, the same command).

The task hand paths were designed with the hand-chosen law, whose strong forearm-rotation term
kept the elbow low for thumb-up hands. With the elbow turned out as real people turn it, many of
those hand orientations ask the arm model for a shoulder rotation beyond its range: on the default
data (seed 0) the IK moves the elbow to a feasible grid angle at 41 % of the knots and finds none
among the 12 cheapest at 19 % (which keep the law's angle; the same command prints both),
against 7 % and 1.5 % with the hand-chosen weights (the generator of commit dd91999). The
generated psi departs from the law wherever these limits bind.

Why this law is plausible: the elbow stays low unless the task demands otherwise (minimum
potential energy / effort: Soechting et al., J. Neurosci. 15(9), 1995; Kim et al., IEEE TBME
59(6), 2012, who predict the swivel angle from the hand pose with a related criterion;
Zanchettin et al., IEEE RAM 20(4), 2013, who find the human swivel angle mostly near the low
elbow posture with task-dependent departures); the hand orientation shifts the swivel angle
through wrist and forearm comfort (Wang, Biol. Cybern. 80, 1999; Cruse, Biol. Cybern. 54, 1986,
posture as a minimum of joint-range "cost"). Subjects differ in segment lengths (within adult
anthropometric ranges: upper arm 0.26-0.33 m, forearm 0.24-0.30 m), in their cost weights
(log-normal, +-30 %) and in their offset (normal, sd 0.128 rad: the spread of the fitted law's
mean residual over the 24 arms of ue_adl), as people choose different postures for the same
hand pose.

**Noise** (Kinect V2-like): a slow trunk sway of the whole arm (about 1.5 cm), per-joint
measurement noise (band-limited 5-8 mm plus 2 mm white), and a hand-orientation noise of about 5
degrees; the swivel angle of the demonstration is computed from the noisy joints, as it would be
from a recording.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_int
from humanlike.datasets.comfort import GRID, comfort_cost, cost_terms, elbow_circle
from humanlike.datasets.demonstration import Demonstration
from humanlike.datasets.features import orthonormal_hand_frame, rotation_to_quat, rotvec_to_rotation
from humanlike.exceptions import IKError, InvalidInputError

__all__ = [
    "TASKS",
    "SubjectParams",
    "random_subject",
    "generate_demonstration",
    "default_demonstrations",
    "elbow_law",
]

TASKS = ("reach", "wipe", "pick_place", "drink", "pour")
"""The five everyday tasks of the default data, in order."""

RATE = 30.0
"""Sample rate of the synthetic recordings [Hz] (Kinect V2)."""

IK_STRIDE = 10
"""Every IK_STRIDE-th sample is solved through the analytic IK (joint limits)."""

_GRID = GRID
_DOWN = np.array([0.0, 0.0, -1.0])
_WORLD_SHOULDER = np.array([0.0, -0.18, 1.35])  # standing subject, world origin on the floor


@dataclass(frozen=True)
class SubjectParams:
    """A synthetic subject: segment lengths [m], cost weights [-], comfort angle, noise [m].

    The default cost weights, ``phi0`` and ``psi_offset`` were fitted to the ue_adl recordings
    (see the module doc: ``python examples/prior_ue_adl.py --calibrate``, rounded to 4
    significant digits); the lengths, ``w_smooth`` and the noise were not.

    Attributes:
        upper_arm: Shoulder to elbow centre [m].
        forearm: Elbow to wrist centre [m].
        hand: Wrist centre to palm centre [m].
        w_height: Weight of the elbow-height (potential energy) term.
        w_wrist: Weight of the wrist-deviation term.
        w_pronation: Weight of the forearm-rotation comfort term.
        w_torso: Weight of the torso-collision term.
        w_back: Weight of the elbow-behind-the-back term.
        w_smooth: Weight of the smoothness term.
        phi0: Most comfortable forearm rotation [rad] (0 = thumb towards the shoulder side).
        psi_offset: Constant added to the cost's arg-min [rad] (negative: elbow turned out).
        noise_pos: Band-limited joint noise [m] (1 sigma).
        noise_rot: Hand orientation noise [rad] (1 sigma).
    """

    upper_arm: float = 0.29
    forearm: float = 0.27
    hand: float = 0.08
    w_height: float = 1.0
    w_wrist: float = 0.3367
    w_pronation: float = 0.01664
    w_torso: float = 0.1511
    w_back: float = 0.001902
    w_smooth: float = 0.5
    phi0: float = 2.274
    psi_offset: float = -0.4767
    noise_pos: float = 0.006
    noise_rot: float = 0.09


_DEFAULT = SubjectParams()

OFFSET_SD = 0.128
"""Spread of ``psi_offset`` between synthetic subjects [rad]: the standard deviation over the 24
arms (subject x side) of ue_adl of the calibrated law's mean residual."""


def random_subject(rng: np.random.Generator) -> SubjectParams:
    """Draw a synthetic subject (see the module docstring for the ranges)."""

    def ln(x: float) -> float:
        return float(x * np.exp(rng.normal(0.0, 0.3)))

    return SubjectParams(
        upper_arm=float(rng.uniform(0.26, 0.33)),
        forearm=float(rng.uniform(0.24, 0.30)),
        hand=float(rng.uniform(0.07, 0.09)),
        w_height=ln(_DEFAULT.w_height),
        w_wrist=ln(_DEFAULT.w_wrist),
        w_pronation=ln(_DEFAULT.w_pronation),
        w_torso=ln(_DEFAULT.w_torso),
        w_back=ln(_DEFAULT.w_back),
        w_smooth=ln(_DEFAULT.w_smooth),
        phi0=float(rng.normal(_DEFAULT.phi0, 0.15)),
        psi_offset=float(rng.normal(_DEFAULT.psi_offset, OFFSET_SD)),
        noise_pos=float(rng.uniform(0.005, 0.008)),
        noise_rot=float(rng.uniform(0.07, 0.10)),
    )


# ---------------------------------------------------------------------- hand paths
def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _yaw(v: NDArray[np.float64], a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _roll_about(t: NDArray[np.float64], a: NDArray[np.float64], ang: float) -> NDArray[np.float64]:
    """Rotate vector t about unit axis a by ang (Rodrigues)."""
    a = _unit(a)
    return t * np.cos(ang) + np.cross(a, t) * np.sin(ang) + a * (a @ t) * (1 - np.cos(ang))


class _Path:
    """Waypoint list -> minimum-jerk samples of (position, along, thumb)."""

    def __init__(self, p, a, th) -> None:
        self.keys = [(np.asarray(p, float), _unit(np.asarray(a, float)), np.asarray(th, float))]
        self.durs: list[float] = []

    def to(self, p, a, th, dur: float, dwell: float = 0.0) -> None:
        self.keys.append((np.asarray(p, float), _unit(np.asarray(a, float)), np.asarray(th, float)))
        self.durs.append(dur)
        if dwell > 0:
            self.keys.append(self.keys[-1])
            self.durs.append(dwell)

    @property
    def duration(self) -> float:
        return float(sum(self.durs))

    def sample(self, n: int, rate: float):
        t = np.arange(n) / rate
        edges = np.concatenate([[0.0], np.cumsum(self.durs)])
        seg = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, len(self.durs) - 1)
        tau = np.clip((t - edges[seg]) / np.array(self.durs)[seg], 0.0, 1.0)
        s = (10 * tau**3 - 15 * tau**4 + 6 * tau**5)[:, None]
        k0 = [self.keys[i] for i in seg]
        k1 = [self.keys[i + 1] for i in seg]
        P0, A0, T0 = (np.array([k[j] for k in k0]) for j in range(3))
        P1, A1, T1 = (np.array([k[j] for k in k1]) for j in range(3))
        return t, P0 + s * (P1 - P0), _unit(A0 + s * (A1 - A0)), T0 + s * (T1 - T0)


def _task_path(task: str, rng: np.random.Generator, scale: float, duration: float) -> _Path:
    """Random waypoints of one task, in the right shoulder frame (x fwd, y left, z up) [m]."""
    up = np.array([0.0, 0.0, 1.0])
    fwd = np.array([1.0, 0.0, 0.0])
    left = np.array([0.0, 1.0, 0.0])
    u = rng.uniform
    table = -0.30 * scale
    rest_p = np.array([0.22, 0.04, -0.36]) * scale
    rest_a = _unit(np.array([1.0, 0.0, -0.6]))
    path = _Path(rest_p, rest_a, up)
    while path.duration < duration:
        if task == "reach":
            tgt = np.array([u(0.30, 0.50), u(-0.32, 0.20), u(-0.28, 0.28)]) * scale
            a = _unit(0.6 * _unit(tgt) + 0.4 * fwd + np.array([0, 0, u(-0.2, 0.2)]))
            # thumb up to palm down (pronation is a negative roll about the forward axis)
            th = _roll_about(up - (up @ a) * a, a, u(-1.5, 0.5))
            path.to(tgt, a, th, u(0.8, 1.4), u(0.2, 0.6))
            path.to(rest_p + rng.normal(0, 0.02, 3) * scale, rest_a, up, u(0.8, 1.3), u(0.1, 0.4))
        elif task == "wipe":
            c = np.array([u(0.28, 0.45), u(-0.22, 0.15), table + 0.02 * scale])
            r = u(0.06, 0.12) * scale
            n_turn = int(rng.integers(2, 5))
            ph0 = u(0, 2 * np.pi)
            direction = rng.choice([-1.0, 1.0])
            for k in range(n_turn * 8 + 1):
                ph = ph0 + direction * k * np.pi / 4
                p = c + r * np.array([np.cos(ph), np.sin(ph), 0.0])
                yaw = np.arctan2(p[1], p[0]) * 0.6 + u(-0.1, 0.1)
                a = _unit(_yaw(np.array([1.0, 0.0, -0.25]), yaw))
                th = _yaw(left, yaw)  # palm down: the thumb points medially
                path.to(p, a, th, u(0.22, 0.32))
            path.to(rest_p, rest_a, up, u(0.8, 1.2), u(0.2, 0.5))
        elif task == "pick_place":
            A = np.array([u(0.30, 0.48), u(-0.25, 0.15), table + 0.05 * scale])
            B = np.array([u(0.30, 0.48), u(-0.25, 0.15), table + 0.05 * scale])
            yaw_a, yaw_b = np.arctan2(A[1], A[0]), np.arctan2(B[1], B[0])
            # side grasp (thumb up) or top grasp (palm down, steeper), either at random
            top = rng.random() < 0.5
            grasp = _unit(np.array([1.0, 0.0, -u(0.6, 1.2) if top else -u(0.2, 0.7)]))
            ga, gb = _yaw(grasp, yaw_a), _yaw(grasp, yaw_b)
            roll = (-1.5, -0.9) if top else (-0.5, 0.4)
            tha = _roll_about(up - (up @ ga) * ga, ga, u(*roll))
            thb = _roll_about(up - (up @ gb) * gb, gb, u(*roll))
            lift = np.array([0, 0, u(0.12, 0.22)]) * scale
            path.to(A + lift, ga, tha, u(0.8, 1.2))
            path.to(A, ga, tha, u(0.4, 0.6), u(0.2, 0.4))
            path.to(A + lift, ga, tha, u(0.4, 0.6))
            path.to(B + lift, gb, thb, u(0.8, 1.3))
            path.to(B, gb, thb, u(0.4, 0.6), u(0.2, 0.4))
            path.to(rest_p, rest_a, up, u(0.8, 1.2), u(0.1, 0.3))
        elif task == "drink":
            cup = np.array([u(0.30, 0.45), u(-0.15, 0.12), table + 0.06 * scale])
            mouth = np.array([u(0.10, 0.16), u(0.12, 0.18), u(0.02, 0.10)]) * scale
            a_tab = _unit(_yaw(fwd, np.arctan2(cup[1], cup[0])) + np.array([0, 0, -0.2]))
            a_m = _unit(np.array([u(0.1, 0.4), 1.0, 0.0]))
            tilt = u(0.4, 1.0)
            th_m = _roll_about(up, a_m, 0.0)
            th_tilt = _unit(up * np.cos(tilt) - fwd * np.sin(tilt))
            path.to(cup + np.array([0, 0, 0.06]) * scale, a_tab, up, u(0.8, 1.2))
            path.to(cup, a_tab, up, u(0.3, 0.5), u(0.2, 0.3))
            path.to(mouth + np.array([0.05, 0, -0.05]) * scale, a_m, th_m, u(0.9, 1.3))
            path.to(mouth, a_m, th_tilt, u(0.4, 0.7), u(0.6, 1.5))
            path.to(mouth + np.array([0.06, 0, -0.08]) * scale, a_m, th_m, u(0.5, 0.8))
            path.to(cup, a_tab, up, u(0.9, 1.3), u(0.2, 0.3))
            path.to(rest_p, rest_a, up, u(0.8, 1.2), u(0.1, 0.3))
        elif task == "pour":
            glass = np.array([u(0.32, 0.48), u(-0.20, 0.15), table + u(0.15, 0.25) * scale])
            a_j = _unit(_yaw(fwd, np.arctan2(glass[1], glass[0]) * 0.5))
            pour = u(0.9, 1.6)
            th_pour = _roll_about(up, a_j, -pour)  # pronation: thumb turns medially and down
            path.to(glass, a_j, up, u(0.9, 1.3), u(0.2, 0.4))
            path.to(
                glass + np.array([0, 0.03, 0.02]) * scale, a_j, th_pour, u(0.8, 1.3), u(0.8, 1.6)
            )
            path.to(glass, a_j, up, u(0.6, 1.0), u(0.2, 0.3))
            path.to(rest_p, rest_a, up, u(0.8, 1.2), u(0.1, 0.3))
        else:  # pragma: no cover - validated by the caller
            raise InvalidInputError(f"unknown task {task!r}")
    return path


# ---------------------------------------------------------------------- the elbow law
def elbow_law(
    W: NDArray[np.float64],
    along: NDArray[np.float64],
    thumb: NDArray[np.float64],
    subject: SubjectParams,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Human-like swivel angles for a wrist path and hand directions (the cost of the module doc).

    Args:
        W: Wrist centres in the right shoulder frame [m], shape ``(n, 3)``, reachable.
        along: Wrist-to-fingers directions, shape ``(n, 3)``.
        thumb: Thumb directions, shape ``(n, 3)``.
        subject: Lengths and weights.

    Returns:
        ``(psi, cost)``: chosen swivel angles [rad], shape ``(n,)`` (the sequential arg-min plus
        ``subject.psi_offset``), and the cost on the grid ``_GRID`` without the smoothness term
        and the offset, shape ``(n, 72)`` (entry ``k`` is the cost of the elbow at
        ``_GRID[k]``; the law then places it at ``_GRID[k] + psi_offset``).
    """
    sp = subject
    terms = cost_terms(W, along, thumb, sp.upper_arm, sp.forearm)
    cost = comfort_cost(
        terms, sp.w_height, sp.w_wrist, sp.w_pronation, sp.w_torso, sp.w_back, sp.phi0
    )
    # Sequential choice with a smoothness term (people do not flip the elbow between samples).
    n = W.shape[0]
    psi = np.empty(n)
    step = _GRID[1] - _GRID[0]
    prev = None
    for i in range(n):
        j = cost[i] if prev is None else cost[i] + sp.w_smooth * (1.0 - np.cos(_GRID - prev))
        k = int(np.argmin(j))
        jm, j0, jp = j[k - 1], j[k], j[(k + 1) % 72]  # parabola through the circular neighbours
        den = jm - 2 * j0 + jp
        off = 0.5 * (jm - jp) / den if den > 1e-12 else 0.0
        prev = _GRID[k] + float(np.clip(off, -1.0, 1.0)) * step
        psi[i] = prev
    return np.angle(np.exp(1j * (psi + sp.psi_offset))), cost


@lru_cache(maxsize=16)
def _arm(L1: float, L2: float, L3: float):
    from humanlike.kinematics import load_human_arm

    return load_human_arm("right", upper_arm=L1, forearm=L2, hand=L3)


def _ik_correct(W, R, psi, cost, subject: SubjectParams) -> tuple[NDArray[np.float64], dict]:
    """Solve the IK at every IK_STRIDE-th sample; move psi to the best feasible grid angle."""
    arm = _arm(round(subject.upper_arm, 6), round(subject.forearm, 6), round(subject.hand, 6))
    n = len(psi)
    knots = np.arange(0, n, IK_STRIDE)
    if knots[-1] != n - 1:
        knots = np.append(knots, n - 1)
    delta = np.zeros(len(knots))
    corrected = infeasible = 0
    q = None
    T = np.eye(4)
    for j, i in enumerate(knots):
        T[:3, :3] = R[i]
        T[:3, 3] = W[i] - R[i] @ np.array([0.0, subject.hand, 0.0])
        try:
            q = arm.ik(T, float(psi[i]), q_seed=q)
            continue
        except IKError:
            pass
        for k in np.argsort(cost[i])[:12]:
            cand = float(_GRID[k]) + subject.psi_offset
            try:
                q = arm.ik(T, cand, q_seed=q)
            except IKError:
                continue
            delta[j] = np.angle(np.exp(1j * (cand - psi[i])))
            corrected += 1
            break
        else:
            infeasible += 1
    d = np.interp(np.arange(n), knots, delta)
    return np.angle(np.exp(1j * (psi + d))), {
        "ik_knots": int(len(knots)),
        "ik_corrected": corrected,
        "ik_infeasible": infeasible,
    }


def _band_noise(rng: np.random.Generator, n: int, dims: int, sigma: float, tau: float):
    """Gaussian noise low-pass filtered with time constant tau [s], std ``sigma``."""
    a = np.exp(-1.0 / (RATE * tau))
    w = rng.normal(0.0, sigma * np.sqrt(1 - a * a), (n, dims))
    out = np.empty_like(w)
    acc = rng.normal(0.0, sigma, dims)
    for i in range(n):
        acc = a * acc + w[i]
        out[i] = acc
    return out


def generate_demonstration(
    task: str,
    seed: int = 0,
    *,
    n_samples: int | None = None,
    subject: SubjectParams | None = None,
    noise: bool = True,
    name: str | None = None,
) -> Demonstration:
    """Generate one synthetic recording of a task (deterministic under ``seed``).

    Args:
        task: One of :data:`TASKS`.
        seed: Seed of the waypoints, the subject (when not given) and the noise.
        n_samples: Number of samples at 30 Hz; default 2000 to 2400 (random).
        subject: The synthetic subject; default :func:`random_subject`.
        noise: Add the Kinect-like noise (trunk sway, joint jitter, orientation noise).
        name: Demonstration name; default the task name.

    Returns:
        A :class:`Demonstration` in a world frame (z up, x the subject's forward, shoulder about
        1.35 m above the floor), with hand orientations, ``source="synthetic"`` and the generator
        parameters in ``meta``.

    Raises:
        InvalidInputError: An unknown ``task``, a ``seed`` that is not an integer >= 0, or
            ``n_samples`` that is not an integer >= 20.
    """
    if task not in TASKS:
        raise InvalidInputError(f"Expected task in {TASKS}, got {task!r}")
    seed = check_int(seed, "seed", 0)
    rng = np.random.default_rng([seed, TASKS.index(task)])
    sp = subject if subject is not None else random_subject(rng)
    n = check_int(n_samples, "n_samples", 20) if n_samples is not None else None
    n = int(rng.integers(2000, 2401)) if n is None else n
    scale = (sp.upper_arm + sp.forearm) / 0.563
    path = _task_path(task, rng, scale, n / RATE + 0.5)
    t, W, A, TH = path.sample(n, RATE)
    # keep the wrist reachable with a bent elbow
    d = np.linalg.norm(W, axis=1)
    dmax = 0.96 * (sp.upper_arm + sp.forearm)
    dmin = abs(sp.upper_arm - sp.forearm) + 0.12
    W = W * (np.clip(d, dmin, dmax) / d)[:, None]
    R = orthonormal_hand_frame(A, TH)
    A = -R[:, :, 1]
    TH = R[:, :, 0]
    psi_law, cost = elbow_law(W, A, TH, sp)
    psi, ik_info = _ik_correct(W, R, psi_law, cost, sp)
    c, r, e1, e2 = elbow_circle(W, sp.upper_arm, sp.forearm)
    E = c + r[:, None] * (np.cos(psi)[:, None] * e1 + np.sin(psi)[:, None] * e2)
    S = np.zeros((n, 3))
    if noise:
        sway = _band_noise(rng, n, 3, 0.015, 1.5)
        S = S + sway
        E = E + sway
        W = W + sway
        S = S + _band_noise(rng, n, 3, 0.6 * sp.noise_pos, 0.15) + rng.normal(0, 0.002, (n, 3))
        E = E + _band_noise(rng, n, 3, sp.noise_pos, 0.15) + rng.normal(0, 0.002, (n, 3))
        W = W + _band_noise(rng, n, 3, sp.noise_pos, 0.15) + rng.normal(0, 0.002, (n, 3))
        rv = _band_noise(rng, n, 3, sp.noise_rot / np.sqrt(3), 0.1)
        R = np.einsum("nij,njk->nik", rotvec_to_rotation(rv), R)
    return Demonstration(
        t=t,
        shoulder=S + _WORLD_SHOULDER,
        elbow=E + _WORLD_SHOULDER,
        wrist=W + _WORLD_SHOULDER,
        hand_quat=rotation_to_quat(R),
        name=name or task,
        subject=f"synthetic-{seed}-{TASKS.index(task)}",
        task=task,
        down=_DOWN.copy(),
        side="right",
        left=np.array([0.0, 1.0, 0.0]),
        source="synthetic",
        meta={
            "synthetic": True,
            "seed": int(seed),
            "subject_params": asdict(sp),
            "psi_true": psi,
            **ik_info,
        },
    )


def default_demonstrations(seed: int = 0) -> list[Demonstration]:
    """The embedded default data: one synthetic recording per task of :data:`TASKS`.

    Five trajectories of 2000-2400 samples (30 Hz), each by a different synthetic subject, with
    hand orientations and Kinect-like noise. Deterministic under ``seed``; takes a few seconds.
    SYNTHETIC data (see the module docstring for the elbow law and its justification).

    Args:
        seed: Seed of the whole set.

    Returns:
        A list of 5 :class:`Demonstration`.

    Raises:
        InvalidInputError: ``seed`` is not an integer >= 0.
    """
    seed = check_int(seed, "seed", 0)
    return [generate_demonstration(task, seed) for task in TASKS]
