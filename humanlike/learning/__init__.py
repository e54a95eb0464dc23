"""Learning the elbow swivel angle from the hand pose: DCNN, FFNN, CFNN, LSTM.

The short API::

    import humanlike
    model = humanlike.fit_swivel()                 # DCNN on the embedded synthetic data
    psi = model.predict(x)                         # x: (6,) or (n, 6) [m, rad]
    psi = model.predict_pose(p, R)                 # hand pose in the shoulder frame
    model.save("dcnn.safetensors"); humanlike.load_swivel("dcnn.safetensors")

Modules, in import order: :mod:`.models` (networks and their configs), :mod:`.inputs` (Eq. 1
and the other network inputs), :mod:`.fast` and :mod:`._kernels` (the compiled prediction
path), :mod:`.swivel_model` (:class:`SwivelModel` and its file format), :mod:`.training`
(:func:`fit_swivel`), :mod:`.report` (the comparison's files) and :mod:`.evaluation`
(:func:`run_comparison`: folds, the parallel runner, aggregation, baselines).
"""

from __future__ import annotations

from humanlike.learning.evaluation import run_comparison
from humanlike.learning.models import (
    CFNN,
    DCNN,
    FFNN,
    LSTM,
    MODEL_KINDS,
    CFNNConfig,
    DCNNConfig,
    FFNNConfig,
    LSTMConfig,
    SwivelConfig,
)
from humanlike.learning.swivel_model import SwivelModel, load_swivel
from humanlike.learning.training import fit_swivel, resolve_data

__all__ = [
    "CFNN",
    "CFNNConfig",
    "DCNN",
    "DCNNConfig",
    "FFNN",
    "FFNNConfig",
    "LSTM",
    "LSTMConfig",
    "MODEL_KINDS",
    "SwivelConfig",
    "SwivelModel",
    "fit_swivel",
    "load_swivel",
    "resolve_data",
    "run_comparison",
]
