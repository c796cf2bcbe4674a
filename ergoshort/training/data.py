"""Training batches: plans -> (augmented) token tensors, deterministic in (seed, epoch, index)."""
from __future__ import annotations

import random
from typing import Sequence

import numpy as np
import torch

from . import augment
from ..core import tokens as tk
from ..core.plan import FloorPlan


def collate(encoded: Sequence[np.ndarray]) -> dict[str, torch.Tensor]:
    n = max(len(e) for e in encoded)
    ids = np.full((len(encoded), n), tk.PAD, np.int64)
    for i, e in enumerate(encoded):
        ids[i, :len(e)] = e
    xy, vertex = tk.indices(ids)
    return {"input_ids": torch.from_numpy(ids), "xy_ids": torch.from_numpy(xy), "vertex_ids": torch.from_numpy(vertex)}


class PlanBatches:
    """Epochs of shuffled batches; `augmentation` is 'random' (a fresh rotation / mirror / room
    order per draw), 'fixed' (the paper's: a fixed expanded set of copies made once), or 'none'."""

    def __init__(self, plans: Sequence[FloorPlan], batch_size: int, seed: int = 0, augmentation: str = "random",
                 fixed_copies: int = 1, bucket: int = 0):
        if augmentation not in ("random", "fixed", "none"):
            raise ValueError(f"augmentation must be random, fixed or none, got {augmentation!r}")
        self.batch_size, self.seed, self.augmentation = batch_size, seed, augmentation
        self.plans = list(plans)
        if augmentation == "fixed":   # paper: ~80k plans expanded to ~159k by augmented copies
            rng = random.Random(seed)
            self.plans += [augment.random_augment(p, rng) for _ in range(fixed_copies) for p in plans]
        if not self.plans:
            raise ValueError("no training plans")
        self.steps_per_epoch = max(len(self.plans) // batch_size, 1)
        # bucketing: within each window of `bucket` batches, plans of similar length share a batch
        # (augmentations keep a plan's length), so batches carry less padding
        self.bucket = bucket
        self.lengths = np.array([tk.sequence_length(len(p.boundary), [len(r.polygon) for r in p.rooms])
                                 for p in self.plans]) if bucket > 1 else None
        self._epoch_order: tuple[int, np.ndarray] | None = None

    def _order(self, epoch: int) -> np.ndarray:
        """The epoch's plan order: a seeded permutation, bucketed by length if asked."""
        if self._epoch_order is not None and self._epoch_order[0] == epoch:
            return self._epoch_order[1]
        rng = np.random.default_rng([self.seed, epoch])
        order = rng.permutation(len(self.plans))
        if self.bucket > 1:
            w = self.bucket * self.batch_size
            chunks = [order[k:k + w] for k in range(0, len(order), w)]
            order = np.concatenate([c[np.argsort(self.lengths[c], kind="stable")] for c in chunks])
            n = self.steps_per_epoch * self.batch_size
            batches = order[:n].reshape(self.steps_per_epoch, self.batch_size)
            order = np.concatenate([batches[rng.permutation(len(batches))].ravel(), order[n:]])
        self._epoch_order = (epoch, order)
        return order

    def batch(self, step: int) -> dict[str, torch.Tensor]:
        """The batch of global step `step` (so a resumed run sees exactly the same data)."""
        epoch, k = divmod(step, self.steps_per_epoch)
        order = self._order(epoch)
        idx = order[k * self.batch_size:(k + 1) * self.batch_size]
        enc = []
        for i in idx:
            p = self.plans[int(i)]
            if self.augmentation == "random":
                p = augment.random_augment(p, random.Random(hash((self.seed, epoch, int(i))) & 0xFFFFFFFF))
            enc.append(np.asarray(tk.encode_ids(p), np.int64))
        return collate(enc)
