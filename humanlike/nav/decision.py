"""From TaiNet's confidences to a steering command: the paper's two rules, calibration, speed.

* **Winner-take-all** (the paper's first approach): ``omega = Omega*[argmax c]``.
* **Confidence-based** (the paper's Eq. 3): ``omega = <Omega*, c>``, the inner product of the
  presets :data:`~humanlike.nav.operator.OMEGA_PRESETS` with the softmax confidences.
* **Local confidence** (beyond the paper): ``omega = sum_{|k - k*| <= 1} c_k Omega*_k /
  sum_{|k - k*| <= 1} c_k``, Eq. 3 over the winner ``k*`` and its two neighbours only. It keeps
  the paper's case (unsure between right and straight: a command between them) but never
  averages a left turn with a right one: where the network is torn between two ways round an
  obstacle (``c`` high on both sides), Eq. 3 gives a command near zero, between the two
  gaps, straight into what both wanted to avoid.
* **Temperature** (beyond the paper): the confidences of a network trained by cross-entropy are
  often over-confident; one scalar ``T`` divides the scores before the softmax, fitted by
  minimising the negative log-likelihood on validation data (:func:`fit_temperature`), so that
  Eq. 3 averages calibrated probabilities. :func:`expected_calibration_error` (10 equal-width
  bins of the top confidence) measures it before and after.
* **Class prior** (beyond the paper, optional): the network is trained on frames drawn with the
  classes equal (the paper's protocol), but the operator drives straight most of the time; a
  softmax trained on a balanced draw estimates ``p(k | image)`` under equal priors. Adding
  ``log(pi_drive / pi_train)`` (:func:`prior_shift`: the classes' shares in the driven pool
  and in the training draw) to the calibrated scores turns it into the estimate under the
  driven mix (Bayes' rule; the label-shift correction of Saerens et al. 2002). Training writes
  both counts into the model file; ``TaiNetPolicy(..., log_prior_shift=...)`` applies it.
* **Confidence-scaled speed** (beyond the paper, optional): ``v = v_cruise * clip((c_max -
  0.2) / 0.8, v_min_frac, 1)``, slower where the network is unsure.

:class:`TaiNetPolicy` puts it together for one frame: check the depth image, run the network
(a frozen TorchScript copy for speed, one thread), apply the rule. One decision (preprocessing
and network, single frame) is timed by ``python benchmarks/nav_decision.py``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError
from humanlike.nav.operator import OMEGA_PRESETS
from humanlike.nav.tainet import TaiNet, prepare

__all__ = [
    "RULES",
    "winner_take_all",
    "confidence_command",
    "local_confidence_command",
    "confidence_speed",
    "prior_shift",
    "fit_temperature",
    "expected_calibration_error",
    "Decision",
    "TaiNetPolicy",
]

RULES = ("wta", "confidence", "local")


def _check_conf(c: object) -> NDArray[np.float64]:
    a = np.asarray(c, dtype=float)
    if a.shape[-1:] != (5,):
        raise InvalidInputError(f"Expected confidences of shape (5,) or (n, 5), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError("Expected finite confidences, got NaN/inf")
    return a


def winner_take_all(c: object, presets: NDArray = OMEGA_PRESETS) -> NDArray[np.float64]:
    """``Omega*[argmax c]`` [rad/s] for confidences ``c`` of shape ``(5,)`` or ``(n, 5)``."""
    a = _check_conf(c)
    return np.asarray(presets)[np.argmax(a, axis=-1)]


def confidence_command(c: object, presets: NDArray = OMEGA_PRESETS) -> NDArray[np.float64]:
    """``<Omega*, c>`` [rad/s] (the paper's Eq. 3) for ``c`` of shape ``(5,)`` or ``(n, 5)``."""
    return _check_conf(c) @ np.asarray(presets)


def local_confidence_command(c: object, presets: NDArray = OMEGA_PRESETS) -> NDArray[np.float64]:
    """Eq. 3 over the winning class and its neighbours only [rad/s] (module docstring), for
    ``c`` of shape ``(5,)`` or ``(n, 5)``.
    """
    a = _check_conf(c)
    k = np.argmax(a, axis=-1)[..., None]
    m = np.where(np.abs(np.arange(5) - k) <= 1, a, 0.0)
    return (m @ np.asarray(presets)) / m.sum(axis=-1)


def confidence_speed(c: object, v_cruise: float, v_min_frac: float = 0.3) -> NDArray[np.float64]:
    """``v_cruise * clip((max c - 0.2) / 0.8, v_min_frac, 1)`` [m/s]."""
    a = _check_conf(c)
    return v_cruise * np.clip((a.max(axis=-1) - 0.2) / 0.8, v_min_frac, 1.0)


def prior_shift(train_counts: object, drive_counts: object) -> NDArray[np.float64]:
    """``log(pi_drive / pi_train)``, shape ``(5,)``: what to add to the calibrated scores of a
    network trained on the class mix ``train_counts`` to judge frames of the mix
    ``drive_counts`` (frames per class 0-4; module docstring). The shares are estimated with
    one frame added to each class (Laplace), so that a class never seen gets a finite shift.

    Raises:
        InvalidInputError: Counts not of shape ``(5,)`` or negative.
    """
    a = np.asarray(train_counts, dtype=float)
    b = np.asarray(drive_counts, dtype=float)
    if a.shape != (5,) or b.shape != (5,) or not (np.all(a >= 0) and np.all(b >= 0)):
        raise InvalidInputError(
            f"Expected two sets of 5 class counts >= 0, got {a.tolist()} and {b.tolist()}"
        )
    a, b = a + 1.0, b + 1.0
    return np.log(b / b.sum()) - np.log(a / a.sum())


def fit_temperature(logits: object, labels: object) -> float:
    """The temperature ``T > 0`` minimising the NLL of ``softmax(logits / T)`` on ``labels``.

    Golden-section search on ``log T`` in ``[log 0.05, log 20]`` (the NLL is unimodal in it).

    Args:
        logits: Scores, shape ``(n, 5)``.
        labels: Classes 0-4, shape ``(n,)``.
    """
    z = torch.as_tensor(np.asarray(logits, dtype=np.float64))
    y = torch.as_tensor(np.asarray(labels, dtype=np.int64))
    if z.ndim != 2 or z.shape[1] != 5 or len(y) != len(z) or len(z) == 0:
        raise InvalidInputError(
            f"Expected logits (n, 5) and n labels, got {tuple(z.shape)} and {tuple(y.shape)}"
        )

    def nll(log_t: float) -> float:
        return float(torch.nn.functional.cross_entropy(z / math.exp(log_t), y))

    a, b = math.log(0.05), math.log(20.0)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = nll(c), nll(d)
    for _ in range(60):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = nll(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = nll(d)
    return float(math.exp(0.5 * (a + b)))


def expected_calibration_error(conf: object, labels: object, bins: int = 10) -> float:
    """ECE: the bin-weighted mean ``|accuracy - mean top confidence|`` over ``bins`` equal
    bins of the top confidence.

    Args:
        conf: Confidences, shape ``(n, 5)``.
        labels: True classes, shape ``(n,)``.
        bins: Number of bins.
    """
    c = _check_conf(conf)
    y = np.asarray(labels)
    top = c.max(axis=1)
    hit = (c.argmax(axis=1) == y).astype(float)
    edges = np.linspace(0.0, 1.0, bins + 1)
    which = np.clip(np.digitize(top, edges[1:-1]), 0, bins - 1)
    ece = 0.0
    for b in range(bins):
        m = which == b
        if m.any():
            ece += m.mean() * abs(hit[m].mean() - top[m].mean())
    return float(ece)


class Decision(NamedTuple):
    """One decision.

    Attributes:
        omega: Angular velocity [rad/s].
        v: Linear speed [m/s] (the cruise speed unless confidence-scaled).
        label: The winning class.
        confidences: Calibrated softmax confidences, shape ``(5,)``.
    """

    omega: float
    v: float
    label: int
    confidences: NDArray[np.float64]


@dataclass
class TaiNetPolicy:
    """Steering from one depth image (module docstring).

    Attributes:
        net: The trained network (its ``temperature`` buffer is used if ``calibrated``).
        rule: ``"wta"``, ``"confidence"`` or ``"local"``.
        calibrated: Divide the scores by the fitted temperature.
        v_cruise: Cruise speed [m/s].
        scale_speed: Scale the speed with the top confidence (:func:`confidence_speed`).
        fast: Run a frozen TorchScript copy (``torch.jit.freeze`` + ``optimize_for_inference``).
        log_prior_shift: Added to the (calibrated) scores, shape ``(5,)`` (:func:`prior_shift`);
            None: the training draw's priors.
    """

    net: TaiNet
    rule: str = "confidence"
    calibrated: bool = True
    v_cruise: float = 0.3
    scale_speed: bool = False
    fast: bool = True
    log_prior_shift: Any = None

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise InvalidInputError(f"Expected rule in {RULES}, got {self.rule!r}")
        self.net.eval()
        self._t = float(self.net.temperature) if self.calibrated else 1.0
        self._shift = np.zeros(5)
        if self.log_prior_shift is not None:
            self._shift = np.asarray(self.log_prior_shift, dtype=float)
            if self._shift.shape != (5,) or not np.all(np.isfinite(self._shift)):
                raise InvalidInputError(
                    f"Expected a finite log_prior_shift of shape (5,), got {self.log_prior_shift!r}"
                )
        self._run: Any = self.net
        if self.fast:
            with warnings.catch_warnings():  # deprecated in favour of torch.compile, which
                warnings.simplefilter("ignore", DeprecationWarning)  # needs a C compiler
                with torch.inference_mode():
                    traced = torch.jit.trace(self.net, torch.zeros(1, 1, 120, 160))
                self._run = torch.jit.optimize_for_inference(torch.jit.freeze(traced.eval()))

    def confidences(self, depth: object) -> NDArray[np.float64]:
        """Calibrated confidences, shape ``(5,)``, for one depth image [m] ``(120, 160)`` (under
        the driven class mix when ``log_prior_shift`` is given).
        """
        x = prepare(depth)
        with torch.inference_mode():
            z = self._run(x)[0].double().numpy()
        z = z / self._t + self._shift
        e = np.exp(z - z.max())
        return e / e.sum()

    def decide(self, depth: object) -> Decision:
        """The command for one depth image [m] (``(120, 160)``, 0 for missing pixels)."""
        c = self.confidences(depth)
        if self.rule == "wta":
            omega = float(winner_take_all(c))
        elif self.rule == "local":
            omega = float(local_confidence_command(c))
        else:
            omega = float(confidence_command(c))
        v = float(confidence_speed(c, self.v_cruise)) if self.scale_speed else self.v_cruise
        return Decision(omega, v, int(np.argmax(c)), c)

    def __call__(self, obs: object) -> Decision:
        """:meth:`decide` on ``obs.depth`` (an :class:`~humanlike.nav.env.Observation`)."""
        return self.decide(obs.depth)  # type: ignore[attr-defined]
