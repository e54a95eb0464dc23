"""Learning the elbow swivel angle from the hand pose: DCNN, FFNN, CFNN, LSTM.

The short API::

    import humanlike
    model = humanlike.fit_swivel()                 # DCNN on the embedded synthetic data
    psi = model.predict(x)                         # x: (6,) or (n, 6) [m, rad]
    psi = model.predict_pose(p, R)                 # hand pose in the shoulder frame
    model.save("dcnn.safetensors"); humanlike.load_swivel("dcnn.safetensors")
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from numpy.typing import ArrayLike

from humanlike.datasets import Demonstration, default_demonstrations, load_demonstrations
from humanlike.exceptions import InvalidInputError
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
from humanlike.learning.training import make_config, train_swivel_model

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


def resolve_data(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None,
    *,
    down: ArrayLike | str | None = None,
    side: str = "right",
    bad_rows: str = "drop",
    segments: int | None = None,
    forward: ArrayLike | str | None = None,
) -> list[Demonstration]:
    """Demonstrations from ``data`` (None: the embedded default), optionally split in segments.

    Args:
        data: Path(s), demonstration(s), or None for the embedded default data
        down: Gravity direction for files that need it.
        side: Arm side to read from files.
        bad_rows: Bad-row policy of the readers.
        segments: Split a single recording into this many contiguous segments.
        forward: The subject's forward direction for single-arm files (arm CSV); default the
            file's x axis made horizontal.
    """
    demos = (
        default_demonstrations()
        if data is None
        else load_demonstrations(data, down=down, side=side, bad_rows=bad_rows, forward=forward)
    )
    if segments:
        if len(demos) != 1:
            raise InvalidInputError(
                f"Expected one recording to split into {segments} segments, got {len(demos)}"
            )
        demos = demos[0].split(int(segments))
    return demos


def fit_swivel(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None = None,
    model: str = "dcnn",
    *,
    down: ArrayLike | str | None = None,
    side: str = "right",
    forward: ArrayLike | str | None = None,
    use_orientation: bool | None = None,
    **config,
) -> SwivelModel:
    """Fit a swivel-angle model on demonstrations.

    Args:
        data: A recording file, a folder, a :class:`~humanlike.datasets.Demonstration`, a list of
            these, or None for the embedded synthetic default data (5 tasks).
        model: ``"dcnn"`` (default), ``"ffnn"``, ``"cfnn"`` or ``"lstm"``.
        down: Gravity direction in the files' frame (e.g. ``"0,0,-1"``); default per format.
        side: Arm side to read from files.
        forward: The subject's forward direction in single-arm files (arm CSV), e.g. ``"0,0,-1"``
            for a camera the subject faces; default the file's x axis made horizontal.
        use_orientation: Force 6-D (True) or 3-D position-only (False) inputs; default 6-D when
            every demonstration has hand orientations.
        **config: Fields of the model's config dataclass (:class:`DCNNConfig`,
            :class:`FFNNConfig`, :class:`CFNNConfig`, :class:`LSTMConfig`), e.g.
            ``max_epochs=40, head="sincos", early_stopping=True, seed=1``.

    Returns:
        The fitted :class:`SwivelModel`.

    Raises:
        InvalidInputError: Unknown model or config option, or 6-D inputs without orientations.
        DataFormatError: A malformed recording.
    """
    cfg = make_config(model, **config)
    demos = resolve_data(data, down=down, side=side, forward=forward)
    return train_swivel_model(model, demos, cfg, use_orientation)
