"""Training batches: plans -> (augmented) token tensors, deterministic in (seed, epoch, index)."""
from __future__ import annotations

import random
from typing import Sequence

import numpy as np
import torch

from . import augment
from . import tokens as tk
from .plan import FloorPlan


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
                 fixed_copies: int = 1):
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

    def batch(self, step: int) -> dict[str, torch.Tensor]:
        """The batch of global step `step` (so a resumed run sees exactly the same data)."""
        epoch, k = divmod(step, self.steps_per_epoch)
        order = np.random.default_rng([self.seed, epoch]).permutation(len(self.plans))
        idx = order[k * self.batch_size:(k + 1) * self.batch_size]
        enc = []
        for i in idx:
            p = self.plans[int(i)]
            if self.augmentation == "random":
                p = augment.random_augment(p, random.Random(hash((self.seed, epoch, int(i))) & 0xFFFFFFFF))
            enc.append(np.asarray(tk.encode_ids(p), np.int64))
        return collate(enc)
