"""How different a model's plans for one boundary are from each other (docs/evaluation.md).

For each prompt, N plans drawn with constrained sampling (seeded, `generation.draws`); over the
plans that parse:
- the mean pairwise dissimilarity, 1 - IoU of the room-type rasters (`realism.raster_iou`:
  cells where both plans put the same room type over cells where either puts a room), the
  per-boundary diversity of House-GAN++ and HouseDiffusion;
- the share of distinct room-type sequences (the types in the order the model wrote them).
Both are averaged over the prompts with at least two parsed plans.
"""
from __future__ import annotations

from itertools import combinations
from typing import Sequence

import numpy as np

from ..core.plan import FloorPlan
from .realism import raster_iou, type_raster


def per_prompt(samples: Sequence[FloorPlan | None]) -> tuple[float, float] | None:
    """(mean pairwise 1 - IoU, distinct sequences in %) of one prompt's samples; None with fewer
    than two parsed plans."""
    plans = [p for p in samples if p is not None]
    if len(plans) < 2:
        return None
    rasters = [type_raster(p, 64) for p in plans]
    dissim = [1.0 - raster_iou(a, b) for a, b in combinations(rasters, 2)]
    sequences = {tuple(int(r.type) for r in p.rooms) for p in plans}
    return float(np.mean(dissim)), 100.0 * len(sequences) / len(plans)


def summarise(groups: Sequence[Sequence[FloorPlan | None]]) -> dict:
    """The diversity measures over prompts, each given as its list of samples."""
    got = [per_prompt(g) for g in groups]
    kept = [x for x in got if x is not None]
    drawn = sum(len(g) for g in groups)
    return {"prompts": len(groups), "prompts_measured": len(kept),
            "samples": max((len(g) for g in groups), default=0),
            "parsed_pct": 100.0 * sum(p is not None for g in groups for p in g) / drawn if drawn else None,
            "pairwise_dissimilarity": float(np.mean([d for d, _ in kept])) if kept else None,
            "distinct_sequences_pct": float(np.mean([s for _, s in kept])) if kept else None}
