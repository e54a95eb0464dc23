"""Imitation that stays safe: SMIL and SMIL-LSTM (seeds/004) trained by BC, DAgger, the paper's
safe imitation, HG-DAgger and a doubt-gated variant, in the indoor world of :mod:`humanlike.nav`.

One concept per module, lowest first:

* :mod:`~.exceptions`: the errors (unknown task, wrong policy output, bad expert, bad resume);
* :mod:`~.protocol`: what a world, an expert and a policy must offer; the action and its checks;
* :mod:`~.toy`: a tiny corridor world for tests and quick checks;
* :mod:`~.encoders`: ResNet-18 (trained from scratch; no weights can be downloaded here) and a
  small CNN, one interface;
* :mod:`~.policies`: SMIL, SMIL-LSTM (summed second layers of the sub-policies) and the per-task
  baseline without sharing;
* :mod:`~.dataset`: the aggregated data set of visited steps (labelled or not), npz files;
* :mod:`~.learner`: a policy with its memory, training (the paper's Adam settings), doubt, files;
* :mod:`~.collection`: ``collect(policy, expert, env, budget)`` and the five algorithms, resumable.

This package imports torch (unlike :mod:`humanlike.nav`).
"""

from humanlike.nav.imitation.collection import (
    ALGORITHMS,
    Budget,
    CollectionResult,
    RuleOptions,
    behaviour_cloning,
    collect,
    dagger,
    doubt_gated,
    hg_dagger,
    safe_imitation,
)
from humanlike.nav.imitation.dataset import Demonstrations
from humanlike.nav.imitation.exceptions import (
    CollectionStateError,
    ExpertError,
    PolicyOutputError,
    UnknownTaskError,
)
from humanlike.nav.imitation.learner import Learner, TrainConfig
from humanlike.nav.imitation.policies import MODELS, PolicyConfig, model_config
from humanlike.nav.imitation.protocol import ImitationEnv, StepInfo

__all__ = [
    "ALGORITHMS",
    "MODELS",
    "Budget",
    "RuleOptions",
    "CollectionResult",
    "collect",
    "behaviour_cloning",
    "dagger",
    "safe_imitation",
    "hg_dagger",
    "doubt_gated",
    "Demonstrations",
    "Learner",
    "TrainConfig",
    "PolicyConfig",
    "model_config",
    "ImitationEnv",
    "StepInfo",
    "UnknownTaskError",
    "PolicyOutputError",
    "ExpertError",
    "CollectionStateError",
]
