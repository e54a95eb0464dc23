"""A trainable policy: a network of :mod:`~.policies`, its training, its memory.

:class:`Learner` is what the collection algorithms drive (``reset``, ``act``, ``doubt``) and
train (``fit``, on the aggregated :class:`~humanlike.nav.imitation.dataset.Demonstrations`).
Training follows the paper (seeds/004 Sec. 4.1.1): Adam, learning rate 5e-4, weight decay 1e-5,
batches of 256 images (SMIL) or 64 sequences (SMIL-LSTM), 30 epochs per iteration in the full
preset, warm-started from the previous iteration's weights ("the newest policy is loaded up and
trained further"). The loss is the mean squared error of the two outputs divided by
``action_scale`` (so that acceleration and angular velocity weigh alike), over labelled steps only.

SMIL-LSTM trains on windows of ``seq_len`` consecutive steps of one episode, its state zero at
each window's start (truncated back-propagation); the loss is masked to the labelled steps, the
unlabelled ones still feed the memory. At run time the state runs over the whole episode and is
reset by :meth:`Learner.reset` (the paper resets it "when a new video begins").

:meth:`Learner.doubt` is the spread of the action over ``k`` dropout samples of the head, the
features computed once: an implicit ensemble (a ``k``-network ensemble would cost ``k`` times
the training); the doubt-gated collection uses it.

Saved as safetensors with the configuration in the metadata (:meth:`Learner.save`,
:meth:`Learner.load`); an unreadable or foreign file raises
:class:`~humanlike.nav.imitation.exceptions.CollectionStateError`.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from numpy.typing import NDArray

from humanlike._io import atomic_path, check_regular_file
from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.dataset import Demonstrations
from humanlike.nav.imitation.exceptions import CollectionStateError
from humanlike.nav.imitation.policies import PerTaskNet, PolicyConfig, SMILNet, build_policy_net
from humanlike.nav.imitation.protocol import check_action, check_task

__all__ = ["TrainConfig", "Learner", "PAPER_TRAIN"]

_FORMAT = "humanlike.nav.imitation.learner/1"


@dataclass(frozen=True)
class TrainConfig:
    """Training of one iteration (defaults: the paper's, seeds/004 Sec. 4.1.1).

    Attributes:
        lr: Adam learning rate.
        weight_decay: Adam weight decay.
        epochs: Epochs per iteration.
        batch: Images per batch (SMIL) or sequences per batch (SMIL-LSTM).
        seq_len: Steps per training window (SMIL-LSTM; ours, the paper gives none).
        val_fraction: Fraction of the episodes held out for the validation loss.
    """

    lr: float = 5e-4
    weight_decay: float = 1e-5
    epochs: int = 30
    batch: int = 256
    seq_len: int = 16
    val_fraction: float = 0.1


PAPER_TRAIN = TrainConfig()
"""The paper's settings; SMIL-LSTM uses ``batch=64``."""


def _to_images(obs: NDArray[np.uint8]) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(obs)).float().div_(255.0)


class Learner:
    """A policy network with its memory, its training and its doubt (module docstring).

    Args:
        cfg: The network's configuration.
        train: The training settings.
        seed: Seed of the initial weights and of the training's shuffling.
    """

    def __init__(self, cfg: PolicyConfig, train: TrainConfig | None = None, seed: int = 0) -> None:
        self.cfg = cfg
        self.train_cfg = train or TrainConfig(batch=64 if cfg.lstm else 256)
        self.seed = int(seed)
        self.net = build_policy_net(cfg, seed)
        self.net.eval()
        self._state: Any = None
        self.history: list[dict[str, float]] = []
        self.fitted = 0

    # ------------------------------------------------------------------ running
    def reset(self) -> None:
        """Forget the LSTM memory (call at the start of every episode)."""
        self._state = None

    def _check_obs(self, obs: NDArray) -> torch.Tensor:
        a = np.asarray(obs, dtype=np.float32)
        if a.ndim != 3 or a.shape[0] != self.cfg.in_channels:
            raise InvalidInputError(
                f"expected an observation of shape ({self.cfg.in_channels}, H, W), got {a.shape}"
            )
        return torch.from_numpy(np.ascontiguousarray(a))

    @torch.no_grad()
    def act(self, obs: NDArray[np.float32], task: int) -> NDArray[np.float64]:
        """Action (2,) [m/s^2, rad/s] for ``obs`` (C, H, W) of ``task``; advances the memory.

        Raises:
            UnknownTaskError: ``task`` is not a task index of the network.
            InvalidInputError: ``obs`` has the wrong shape.
        """
        task = check_task(task, self.cfg.n_tasks)
        x = self._check_obs(obs)[None, None]
        out, self._state = self.net(x, torch.tensor([task]), self._state)
        return check_action(out[0, 0].numpy().astype(np.float64))

    @torch.no_grad()
    def act_batch(
        self, obs: NDArray[np.float32], task: NDArray[np.int64], state: Any = None
    ) -> tuple[NDArray[np.float64], Any]:
        """Actions ``(B, 2)`` for ``B`` parallel episodes (images ``(B, C, H, W)``, tasks ``(B,)``).

        The memory is passed in and out (``state``; None at the episodes' start), so that
        episodes running in lock-step share one forward pass.
        """
        x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))[:, None]
        out, state = self.net(x, torch.as_tensor(task, dtype=torch.long), state)
        return out[:, 0].numpy().astype(np.float64), state

    @torch.no_grad()
    def doubt(self, obs: NDArray[np.float32], task: int, k: int = 8) -> float:
        """Spread of the action over ``k`` dropout samples of the head (units: ``action_scale``).

        The mean over the two outputs of the standard deviation; does not advance the memory.
        """
        task = check_task(task, self.cfg.n_tasks)
        x = self._check_obs(obs)[None, None]
        net = cast(SMILNet, self.net.nets[task] if isinstance(self.net, PerTaskNet) else self.net)
        t_in = torch.tensor([0 if isinstance(self.net, PerTaskNet) else task])
        z = net.encoder(x[:, 0])
        if net.lstm is not None:
            seq, _ = net.lstm(z[:, None], self._state)
            z = seq[:, 0]
        head = net.head
        head.train()  # dropout on: each call draws another mask
        try:
            outs = torch.stack([head(z, t_in)[0] for _ in range(k)])
        finally:
            head.eval()
        scale = torch.tensor(self.cfg.action_scale, dtype=torch.float32)
        return float((outs.std(0) / scale).mean())

    # ------------------------------------------------------------------ training
    def _windows(
        self, data: Demonstrations, episodes: NDArray[np.int64]
    ) -> list[NDArray[np.int64]]:
        """Row indices of the training windows of ``episodes`` (each in time order)."""
        L = self.train_cfg.seq_len if self.cfg.lstm else 1
        out: list[NDArray[np.int64]] = []
        order = np.lexsort((data.t, data.episode))
        ep_sorted = data.episode[order]
        for e in episodes:
            lo, hi = np.searchsorted(ep_sorted, [e, e + 1])
            rows = order[lo:hi]
            if not self.cfg.lstm:
                out.extend(r[None] for r in rows[data.labelled[rows]])
                continue
            for s in range(0, len(rows), L):
                w = rows[s : s + L]
                if data.labelled[w].any():
                    out.append(w)
        return out

    def _loss(self, data: Demonstrations, windows: list[NDArray[np.int64]]) -> torch.Tensor:
        L = max(len(w) for w in windows)
        idx = np.zeros((len(windows), L), dtype=np.int64)
        valid = np.zeros((len(windows), L), dtype=bool)
        for i, w in enumerate(windows):
            idx[i, : len(w)] = w
            valid[i, : len(w)] = True
        mask = torch.from_numpy(valid & data.labelled[idx])
        x = _to_images(data.obs[idx.reshape(-1)]).reshape(len(windows), L, *data.obs.shape[1:])
        task = torch.from_numpy(data.task[idx[:, 0]])
        pred, _ = self.net(x, task)
        scale = torch.tensor(self.cfg.action_scale, dtype=torch.float32)
        err = ((pred - torch.from_numpy(data.label[idx])) / scale) ** 2
        m = mask[..., None].float()
        return (err * m).sum() / (2.0 * m.sum().clamp(min=1.0))

    def fit(self, data: Demonstrations, epochs: int | None = None) -> list[dict[str, float]]:
        """Train on ``data`` (warm start) for ``epochs`` (default: the config's); return the losses.

        Each entry: ``{"epoch", "train_loss", "val_loss"}`` (``val_loss`` NaN when too few
        episodes for a validation split).

        Raises:
            InvalidInputError: ``data`` has no labelled row, or images of another channel count.
        """
        if data.n_labels == 0:
            raise InvalidInputError("expected a data set with at least one labelled step, got none")
        if data.obs.shape[1] != self.cfg.in_channels:
            raise InvalidInputError(
                f"expected images with {self.cfg.in_channels} channel(s), got {data.obs.shape[1]}"
            )
        tc = self.train_cfg
        epochs = tc.epochs if epochs is None else int(epochs)
        rng = np.random.default_rng([self.seed, self.fitted])
        torch.manual_seed(self.seed * 1000 + self.fitted)
        eps = np.unique(data.episode)
        n_val = int(round(tc.val_fraction * len(eps))) if len(eps) >= 10 else 0
        val_eps = rng.choice(eps, size=n_val, replace=False) if n_val else np.zeros(0, np.int64)
        train_w = self._windows(data, np.setdiff1d(eps, val_eps))
        val_w = self._windows(data, val_eps) if n_val else []
        if not train_w:
            train_w, val_w = self._windows(data, eps), []
        opt = torch.optim.Adam(self.net.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
        hist = []
        for ep in range(epochs):
            self.net.train()
            perm = rng.permutation(len(train_w))
            total, count = 0.0, 0
            for s in range(0, len(perm), tc.batch):
                batch = [train_w[i] for i in perm[s : s + tc.batch]]
                if len(batch) < 2 and len(perm) > 2:  # batch norm needs more than one image
                    continue
                loss = self._loss(data, batch)
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(batch)
                count += len(batch)
            self.net.eval()
            val = float("nan")
            if val_w:
                with torch.no_grad():
                    vals = [
                        float(self._loss(data, val_w[s : s + tc.batch]))
                        * len(val_w[s : s + tc.batch])
                        for s in range(0, len(val_w), tc.batch)
                    ]
                val = sum(vals) / len(val_w)
            hist.append({"epoch": float(ep), "train_loss": total / max(count, 1), "val_loss": val})
        self.fitted += 1
        self.history.extend(hist)
        self.reset()
        return hist

    # ------------------------------------------------------------------ files
    def save(self, path: str | Path) -> Path:
        """Write weights and configuration (safetensors) atomically; return the path."""
        from safetensors.torch import save_file

        meta = {
            "format": _FORMAT,
            "policy": json.dumps(asdict(self.cfg)),
            "train": json.dumps(asdict(self.train_cfg)),
            "seed": str(self.seed),
            "fitted": str(self.fitted),
            "history": json.dumps(self.history),
        }
        state = {k: v.detach().contiguous() for k, v in self.net.state_dict().items()}
        p = Path(path)
        with atomic_path(p) as tmp:
            save_file(state, str(tmp), metadata=meta)
        return p

    @classmethod
    def load(cls, path: str | Path) -> Learner:
        """Read a learner written by :meth:`save`.

        Raises:
            CollectionStateError: The file is missing, not safetensors, of another format, or
                its tensors do not fit its configuration.
        """
        from safetensors import safe_open

        p = Path(path)
        check_regular_file(p, "policy file", CollectionStateError)
        try:
            with safe_open(str(p), framework="pt") as f:
                meta = f.metadata() or {}
                state = {k: f.get_tensor(k) for k in f.keys()}
        except Exception as exc:  # safetensors raises its own error types
            raise CollectionStateError(
                f"{p}: expected a policy file written by Learner.save, got an unreadable "
                f"file ({exc})"
            ) from None
        if meta.get("format") != _FORMAT:
            raise CollectionStateError(
                f"{p}: expected format {_FORMAT!r}, got {meta.get('format')!r}"
            )
        try:
            pc = json.loads(meta["policy"])
            pc["hidden"] = tuple(pc["hidden"])
            pc["action_scale"] = tuple(pc["action_scale"])
            tc = TrainConfig(**json.loads(meta["train"]))
            learner = cls(PolicyConfig(**pc), tc, int(meta["seed"]))
            learner.net.load_state_dict(state)
            learner.fitted = int(meta["fitted"])
            learner.history = json.loads(meta["history"])
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CollectionStateError(
                f"{p}: expected a consistent policy file, got {exc}"
            ) from None
        learner.net.eval()
        return learner

    def restore(self, path: str | Path) -> None:
        """Load the weights, training count and history saved by :meth:`save` into this learner.

        Raises:
            CollectionStateError: The file is unreadable or holds another configuration.
        """
        other = Learner.load(path)
        if other.cfg != self.cfg or other.train_cfg != self.train_cfg:
            raise CollectionStateError(
                f"{path}: expected a policy of configuration {asdict(self.cfg)} trained with "
                f"{asdict(self.train_cfg)}, got {asdict(other.cfg)} with {asdict(other.train_cfg)}"
            )
        self.net.load_state_dict(other.net.state_dict())
        self.fitted, self.history, self.seed = other.fitted, other.history, other.seed
        self.net.eval()
        self.reset()

    @property
    def net_kind(self) -> str:
        """``"smil"``, ``"smil-lstm"``, ``"pertask"`` or ``"pertask-lstm"``."""
        base = "pertask" if isinstance(self.net, PerTaskNet) else "smil"
        return base + ("-lstm" if self.cfg.lstm else "")
