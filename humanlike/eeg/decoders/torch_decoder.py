"""Training of the PyTorch decoders (CNN-LSTM, EEGNet) behind the :class:`Decoder` interface.

Adam, cross entropy over the two softmax classes (the paper's binary cross entropy), a fixed
number of epochs (20, as in the paper; no early stopping, which would need a validation split
taken from the 30 training trials and would choose the epoch on it), mini-batches of 32, each
window augmented on the fly (:func:`~humanlike.eeg.augment.augment_batch`). Training and
prediction run on one CPU thread by default (``TrainConfig.threads``), deterministic for a seed.
:meth:`TorchDecoder.fine_tune` continues the training of a fitted network on new data (the
transfer from executed to imagined movement).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_int, check_range
from humanlike.eeg.augment import augment_batch
from humanlike.eeg.decoders.base import Decoder, check_labels, check_windows
from humanlike.eeg.exceptions import DecoderError
from humanlike.exceptions import InvalidInputError

__all__ = ["TrainConfig", "TorchDecoder", "NETWORKS"]

NETWORKS = ("cnn_lstm", "eegnet")


@dataclass
class TrainConfig:
    """Training options of a :class:`TorchDecoder`.

    Raises:
        InvalidInputError: ``epochs``, ``batch_size`` or ``threads`` that are not an integer
            >= 1, a ``seed`` that is not an integer >= 0, an ``lr`` that is not a finite
            number > 0 or a ``weight_decay`` that is not one >= 0.
    """

    epochs: int = 20  # the paper's 20
    lr: float = 1e-3  # Adam learning rate
    batch_size: int = 32
    weight_decay: float = 0.0  # Adam's L2 term
    augment: bool = True  # flip / noise / frequency shift on the fly
    seed: int = 0
    threads: int = 1  # torch CPU threads

    def __post_init__(self) -> None:
        """Refuse a training that cannot run (InvalidInputError naming the field)."""
        check_int(self.epochs, "epochs", 1)
        check_range(self.lr, "lr", 0.0, None, lo_open=True)
        check_int(self.batch_size, "batch_size", 1)
        check_range(self.weight_decay, "weight_decay", 0.0, None)
        check_int(self.seed, "seed", 0)
        check_int(self.threads, "threads", 1)


class TorchDecoder(Decoder):
    """A PyTorch network (``"cnn_lstm"`` or ``"eegnet"``) trained as the paper trains.

    Args:
        network: One of :data:`NETWORKS`.
        train: :class:`TrainConfig`.
        net_options: Overrides of the network's config (``CNNLSTMConfig``/``EEGNetConfig``
            fields other than the input size, which comes from the data).
    """

    def __init__(
        self, network: str = "cnn_lstm", train: TrainConfig | None = None, **net_options
    ) -> None:
        super().__init__()
        if network not in NETWORKS:
            raise InvalidInputError(f"Expected a network in {NETWORKS}, got {network!r}")
        self.network = network
        self.name = network
        self.train = train or TrainConfig()
        self.net_options = net_options
        self.model_ = None
        self.history_: list[float] = []
        self.val_history_: list[float] = []

    def _build(self, n_channels: int, n_samples: int):
        import torch

        torch.manual_seed(self.train.seed)
        if self.network == "cnn_lstm":
            from humanlike.eeg.decoders.cnn_lstm import CNNLSTM, CNNLSTMConfig

            cnn = CNNLSTMConfig(n_channels, n_samples, **self.net_options)
            self._check_length(n_samples, cnn.pool**2, f"two average pools of {cnn.pool}")
            return CNNLSTM(cnn)
        from humanlike.eeg.decoders.eegnet import EEGNet, EEGNetConfig

        net = EEGNetConfig(n_channels, n_samples, **self.net_options)
        self._check_length(
            n_samples, net.pool1 * net.pool2, f"average pools of {net.pool1} and {net.pool2}"
        )
        return EEGNet(net)

    def _check_length(self, n_samples: int, least: int, why: str) -> None:
        """Refuse windows the network's pools reduce to nothing (torch's RuntimeError)."""
        if n_samples < least:
            raise DecoderError(
                f"{self.name}: expected windows of at least {least} samples ({why}), got "
                f"{n_samples}"
            )

    def _train(
        self, X: NDArray, y: NDArray[np.int64], cfg: TrainConfig, val: tuple | None = None
    ) -> None:
        import torch

        torch.set_num_threads(cfg.threads)
        model = self.model_
        assert model is not None
        opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
        loss_fn = torch.nn.CrossEntropyLoss()
        rng = np.random.default_rng(cfg.seed)
        yt = torch.as_tensor(y)
        n = X.shape[0]
        constrain = getattr(model, "apply_constraints", None)
        model.train()
        for _ in range(cfg.epochs):
            order = rng.permutation(n)
            total = 0.0
            for b in range(0, n, cfg.batch_size):
                idx = order[b : b + cfg.batch_size]
                if idx.size < 2:  # batch norm needs two samples
                    continue
                xb = augment_batch(X[idx], rng) if cfg.augment else X[idx].astype(np.float32)
                opt.zero_grad()
                loss = loss_fn(model(torch.from_numpy(xb)), yt[idx])
                loss.backward()
                opt.step()
                if constrain is not None:
                    constrain()
                total += float(loss.item()) * idx.size
            self.history_.append(total / n)
            if val is not None:  # eval-mode forward: no dropout draw, the training path is kept
                model.eval()
                with torch.no_grad():
                    xv = torch.from_numpy(np.ascontiguousarray(val[0], dtype=np.float32))
                    self.val_history_.append(float(loss_fn(model(xv), torch.as_tensor(val[1]))))
                model.train()
        model.eval()

    def _fit(self, X: NDArray, y: NDArray[np.int64]) -> None:
        self.model_ = self._build(X.shape[1], X.shape[2])
        self.history_ = []
        self.val_history_ = []
        self._train(X, y, self.train)

    def fit_tracked(self, X: NDArray, y: NDArray, X_val: NDArray, y_val: NDArray) -> TorchDecoder:
        """:meth:`fit`, and the cross entropy of ``(X_val, y_val)`` after every epoch in
        ``val_history_`` (for choosing the epochs on a validation split of the training data;
        the training itself is the same as :meth:`fit`'s).
        """
        A = check_windows(X)
        lab = check_labels(y, A.shape[0])
        V = check_windows(X_val, A.shape[1], A.shape[2])
        vl = check_labels(y_val, V.shape[0])
        self.n_channels_ = self.n_samples_ = None  # not fitted until the training is done
        self.model_ = self._build(A.shape[1], A.shape[2])
        self.history_ = []
        self.val_history_ = []
        self._train(A, lab, self.train, (V, vl))
        self.n_channels_, self.n_samples_ = int(A.shape[1]), int(A.shape[2])
        return self

    def fine_tune(
        self, X: NDArray, y: NDArray, epochs: int | None = None, lr: float | None = None
    ) -> TorchDecoder:
        """Continue training the fitted network on ``X``, ``y`` (all layers, fresh Adam).

        Args:
            X: Windows of the fitted shape.
            y: Labels 0/1.
            epochs: Epochs (default the training config's).
            lr: Learning rate (default the training config's).

        Raises:
            DecoderError: Not fitted yet, or windows of another shape.
            InvalidInputError: ``epochs`` or ``lr`` that :class:`TrainConfig` refuses.
        """
        if self.model_ is None:
            raise DecoderError(f"{self.name}: expected fit() before fine_tune(), got neither")
        A = check_windows(X, self.n_channels_, self.n_samples_)
        lab = check_labels(y, A.shape[0])
        cfg = replace(
            self.train,
            epochs=self.train.epochs if epochs is None else int(epochs),
            lr=self.train.lr if lr is None else float(lr),
            seed=self.train.seed + 1,
        )
        self._train(A, lab, cfg)
        return self

    def _predict_proba(self, X: NDArray) -> NDArray:
        import torch

        assert self.model_ is not None
        torch.set_num_threads(self.train.threads)
        with torch.no_grad():
            logits = self.model_(torch.from_numpy(np.ascontiguousarray(X, dtype=np.float32)))
            return torch.softmax(logits, dim=1).numpy()
