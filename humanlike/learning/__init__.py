"""Learning the elbow swivel angle from the hand pose: DCNN, FFNN, CFNN, LSTM.

The short API::

    import humanlike
    model = humanlike.fit_swivel()                 # DCNN on the embedded synthetic data
    psi = model.predict(x)                         # x: (6,) or (n, 6) [m, rad]
    psi = model.predict_pose(p, R)                 # hand pose in the shoulder frame
    model.save("dcnn.safetensors"); humanlike.load_swivel("dcnn.safetensors")
"""

from __future__ import annotations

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
    TrainConfig,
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
    "SwivelModel",
    "TrainConfig",
    "fit_swivel",
    "load_swivel",
    "resolve_data",
]
