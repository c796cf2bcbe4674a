"""Training batches: deterministic in (seed, epoch, step), every plan once an epoch, bucketing cuts padding."""
import random

import numpy as np

from ergoshort.core import tokens as tk
from ergoshort.training.data import PlanBatches
from synthetic import guillotine_plan


def plans(n=96):
    rng = random.Random(1)
    return [guillotine_plan(rng, rng.randrange(2, 9), str(i)) for i in range(n)]


def ids_of(batches, step):
    return batches.batch(step)["input_ids"]


def test_batches_repeat_and_cover_each_plan_once_an_epoch():
    ps = plans()
    for bucket in (0, 4):
        b = PlanBatches(ps, 8, seed=3, augmentation="none", bucket=bucket)
        again = PlanBatches(ps, 8, seed=3, augmentation="none", bucket=bucket)
        assert all(np.array_equal(ids_of(b, s), ids_of(again, s)) for s in range(0, 30, 7))
        seen = sorted(int(i) for i in b._order(0)[: b.steps_per_epoch * 8])
        assert seen == sorted(set(seen)) and len(seen) == b.steps_per_epoch * 8


def test_bucketing_cuts_padding():
    ps = plans(192)
    pad = {}
    for bucket in (0, 8):
        b = PlanBatches(ps, 8, seed=0, augmentation="none", bucket=bucket)
        ids = [ids_of(b, s) for s in range(b.steps_per_epoch)]
        pad[bucket] = sum(int((x == tk.PAD).sum()) for x in ids) / sum(x.numel() for x in ids)
    assert pad[8] < 0.6 * pad[0]
