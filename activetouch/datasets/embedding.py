"""A learned tap embedding: a small network that maps raw tap features to the pose they encode."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from activetouch.datasets.features import TapFeatures
from activetouch.tasks.datasets import cache_dir

if TYPE_CHECKING:
    from activetouch.datasets.bristol import BristolRecording

_VERSION = 1  # bump when training changes in a way the parameters do not show


class PoseEmbedding(TapFeatures):
    """Raw tap features (e.g. pin displacements) -> a few numbers that predict the tap's pose.

    A two-hidden-layer MLP (torch, AdamW, one CPU thread, seeded) regresses
    the labels from the standardised raw features: each periodic label as
    its sine and cosine, each other label scaled to [-1, 1]. Its outputs
    are the embedding, a low-dimensional observation that the project's
    observation models (a neural Gaussian likelihood, a histogram
    likelihood) can model well. The training recording's own embeddings are
    cross-fitted: ``folds`` networks each train on the other folds and embed
    their own, so the observation model fitted on them sees held-out errors;
    other recordings get the folds' mean. Trained weights are cached on
    disk (see :func:`~activetouch.tasks.datasets.cache_dir`).

    Parameters
    ----------
    base : TapFeatures
        The raw features (fitted on the same training recording).
    labels : sequence of str
        Labels regressed, e.g. ``("pose_2", "pose_6", "pose_3")``.
    periodic : mapping of str to float
        Period of each angular label (degrees).
    hidden : int
        Width of both hidden layers.
    epochs : int
        Training epochs (mini-batches of 64).
    folds : int
        Cross-fitting folds (>= 2).
    seed : int
        Seeds the folds and the weights.
    cache : path or bool, optional
        Where trained weights are kept; ``False``: never cached.
    """

    def __init__(
        self,
        base: TapFeatures,
        labels: Sequence[str],
        periodic: dict[str, float] | None = None,
        hidden: int = 256,
        epochs: int = 30,
        folds: int = 2,
        seed: int = 0,
        cache: str | os.PathLike | bool | None = None,
    ) -> None:
        super().__init__(None)
        if int(folds) < 2 or int(epochs) < 1 or int(hidden) < 1:
            raise ValueError("folds must be >= 2, epochs and hidden >= 1")
        self.base, self.labels = base, tuple(labels)
        self.periodic = dict(periodic or {})
        self.hidden, self.epochs, self.folds, self.seed = int(hidden), int(epochs), int(folds), seed
        self.cache = cache
        self._nets: list = []
        self._fitted_on: BristolRecording | None = None
        self._train_embedding: np.ndarray | None = None

    # -- targets -------------------------------------------------------------
    def targets(self, recording: BristolRecording) -> np.ndarray:
        """The regression targets of every tap, shape (n, outputs)."""
        cols = []
        for name in self.labels:
            v = recording.label(name).astype(float)
            if name in self.periodic:
                phi = 2 * np.pi * v / self.periodic[name]
                cols += [np.sin(phi), np.cos(phi)]
            else:
                lo, hi = self._ranges[name]
                cols.append(2 * (v - lo) / max(hi - lo, 1e-12) - 1)
        return np.stack(cols, axis=1)

    def raw(self, recording: BristolRecording) -> np.ndarray:
        return (self.base.transform(recording) - self._mu) / self._sd

    # -- training --------------------------------------------------------------
    def fit(self, recording: BristolRecording) -> PoseEmbedding:
        import torch

        self.base.fit(recording)
        x = self.base.transform(recording)
        self._mu, self._sd = x.mean(0), x.std(0) + 1e-6
        self._ranges = {
            n: (float(recording.label(n).min()), float(recording.label(n).max()))
            for n in self.labels
            if n not in self.periodic
        }
        x = (x - self._mu) / self._sd
        y = self.targets(recording)
        fold = np.random.default_rng(self.seed).permutation(len(x)) % self.folds
        self._nets, out = [], np.empty_like(y)
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            for f in range(self.folds):
                net = self._trained(x[fold != f], y[fold != f], self.seed * 1000 + f)
                self._nets.append(net)
                out[fold == f] = self._apply([net], x[fold == f])
        finally:
            torch.set_num_threads(threads)
        self.mean_ = np.zeros(y.shape[1])
        self._fitted_on, self._train_embedding = recording, out
        return self

    def transform(self, recording: BristolRecording) -> np.ndarray:
        """The embedding (n, outputs); the training recording's own taps are cross-fitted."""
        if not self._nets:
            raise RuntimeError("PoseEmbedding is not fitted; call fit(train) first")
        if recording is self._fitted_on and self._train_embedding is not None:
            return self._train_embedding
        return self._apply(self._nets, self.raw(recording))

    def fit_transform(self, recording: BristolRecording) -> np.ndarray:
        return self.fit(recording).transform(recording)

    def _network(self, n_in: int, n_out: int):
        import torch

        h = self.hidden
        return torch.nn.Sequential(
            torch.nn.Linear(n_in, h), torch.nn.GELU(), torch.nn.Dropout(0.1),
            torch.nn.Linear(h, h), torch.nn.GELU(), torch.nn.Linear(h, n_out),
        )  # fmt: skip

    def _trained(self, x: np.ndarray, y: np.ndarray, seed: int):
        import torch

        key = hashlib.sha256()
        for a in (x, y):
            key.update(np.ascontiguousarray(a, dtype=np.float32).tobytes())
        key.update(f"{_VERSION}:{self.hidden}:{self.epochs}:{seed}".encode())
        path = None
        if self.cache is not False:
            base = cache_dir(None if self.cache is None or self.cache is True else self.cache)
            path = base / f"embedding-{key.hexdigest()[:16]}.npz"
        torch.manual_seed(seed)
        net = self._network(x.shape[1], y.shape[1])
        if path is not None and path.is_file():
            try:
                with np.load(path, allow_pickle=False) as z:
                    net.load_state_dict({k: torch.from_numpy(z[k]) for k in z.files})
                return net.eval()
            except (ValueError, OSError, KeyError, RuntimeError):
                path.unlink()  # a corrupt cache entry is retrained, never trusted
        xs = torch.tensor(x, dtype=torch.float32)
        ys = torch.tensor(y, dtype=torch.float32)
        opt = torch.optim.AdamW(net.parameters(), 1e-3, weight_decay=1e-2)
        batches = (len(xs) + 63) // 64
        sched = torch.optim.lr_scheduler.OneCycleLR(opt, 2e-3, total_steps=self.epochs * batches)
        gen = torch.Generator().manual_seed(seed)
        for _ in range(self.epochs):
            net.train()
            for b in torch.randperm(len(xs), generator=gen).split(64):
                opt.zero_grad()
                torch.nn.functional.mse_loss(net(xs[b]), ys[b]).backward()
                opt.step()
                sched.step()
        net.eval()
        if path is not None:
            path.parent.mkdir(parents=True, exist_ok=True)
            partial = path.with_name(f"{path.stem}.{os.getpid()}.tmp")
            with open(partial, "wb") as fh:
                np.savez(fh, **{k: v.detach().numpy() for k, v in net.state_dict().items()})
            os.replace(partial, path)
        return net

    @staticmethod
    def _apply(nets: list, x: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            xs = torch.tensor(x, dtype=torch.float32)
            return np.mean([n(xs).numpy() for n in nets], axis=0).astype(float)

    def decode(self, embedding: np.ndarray) -> dict[str, np.ndarray]:
        """The labels an embedding predicts (angles via atan2 of their sine and cosine)."""
        e, out, j = np.asarray(embedding, dtype=float), {}, 0
        for name in self.labels:
            if name in self.periodic:
                p = self.periodic[name]
                out[name] = np.arctan2(e[:, j], e[:, j + 1]) * p / (2 * np.pi)
                j += 2
            else:
                lo, hi = self._ranges[name]
                out[name] = (e[:, j] + 1) / 2 * (hi - lo) + lo
                j += 1
        return out
