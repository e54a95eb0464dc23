"""EEG decoders behind one interface (:class:`Decoder`: ``fit``, ``predict_proba``).

==================  ==========================================================================
name                decoder
==================  ==========================================================================
``cnn_lstm``        the CNN-LSTM of seeds/003 with our layer sizes (:mod:`.cnn_lstm`)
``eegnet``          EEGNet-8,2 (Lawhern et al. 2018) (:mod:`.eegnet`)
``csp_lda``         CSP + shrinkage LDA (MNE-Python, scikit-learn) (:mod:`.csp_lda`)
``tangent_space``   tangent space + logistic regression (pyriemann) (:mod:`.tangent_space`)
==================  ==========================================================================

Only :mod:`.base` is imported here; :func:`make_decoder` imports the one asked for (torch,
pyriemann and MNE load on first use).
"""

from __future__ import annotations

from humanlike._checks import check_int
from humanlike.eeg.decoders.base import Decoder
from humanlike.exceptions import InvalidInputError

__all__ = ["DECODERS", "Decoder", "make_decoder"]

DECODERS = ("cnn_lstm", "eegnet", "csp_lda", "tangent_space")


def make_decoder(name: str, seed: int = 0, epochs: int | None = None) -> Decoder:
    """A new, unfitted decoder by name (one of :data:`DECODERS`).

    Args:
        name: Decoder name.
        seed: Seed of the PyTorch decoders' initialisation, batches and augmentation.
        epochs: Training epochs of the PyTorch decoders (default 20, the paper's).

    Raises:
        InvalidInputError: Unknown name (the message lists the known ones), a ``seed`` that
            is not an integer >= 0 or ``epochs`` that are not an integer >= 1 (or None).
    """
    check_int(seed, "seed", 0)
    if epochs is not None:
        check_int(epochs, "epochs", 1)
    if name == "csp_lda":
        from humanlike.eeg.decoders.csp_lda import CSPLDA

        return CSPLDA()
    if name == "tangent_space":
        from humanlike.eeg.decoders.tangent_space import TangentSpaceLR

        return TangentSpaceLR()
    if name in ("cnn_lstm", "eegnet"):
        from humanlike.eeg.decoders.torch_decoder import TorchDecoder, TrainConfig

        cfg = TrainConfig(seed=seed) if epochs is None else TrainConfig(seed=seed, epochs=epochs)
        return TorchDecoder(name, cfg)
    raise InvalidInputError(f"Expected a decoder name in {DECODERS}, got {name!r}")
