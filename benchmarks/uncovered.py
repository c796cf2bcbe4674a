"""Why constrained plans stay uncovered: for each plan of a generated file that carries the
`uncovered` error, its worst free region, by kind. Prints JSON: per file the plans, the uncovered
ones, the median share of the boundary they leave free, and the count per kind of worst region.

python benchmarks/uncovered.py G.jsonl [G2.jsonl ...]

Kinds, worst first (a plan counts under the worst kind among its free regions):
- `room`: a room of a type the plan may still add could take the region (its minimum area and
  width, on the outline where the type must be, no strip under a passage): the decoder had a
  room to write there and did not (retries ran out, or as a last room it was narrow, had a hole
  or too many vertices);
- `strip`: narrower than a passage (0.9 m) everywhere, or too small for a room of any type;
- `used_up`: a room could take it, but only of a type at its count limit for the plan's size;
- `sliver`: narrower than the narrowest leftover an edge may leave (`gap`).
"""
import json
import sys
from collections import Counter

import numpy as np

KINDS = ("room", "strip", "used_up", "sliver")


def free_regions(plan):
    """(labels, count, outside) of the boundary's cells that no room covers (cell centres)."""
    from scipy import ndimage

    from ergoshort.decoding.grid import boundary_cells
    inside = boundary_cells(plan.boundary)
    free = inside.copy()
    for r in plan.rooms:
        free &= ~boundary_cells(r.polygon)
    labels, n = ndimage.label(free)
    return labels, n, ~inside


def kind_of(region, outside, counts, limit, tables) -> str:
    import torch

    from ergoshort.decoding.grid import largest_square
    from ergoshort.decoding.rules.tiling import PASSAGE, takeable
    every = torch.ones(len(counts), dtype=torch.bool)
    may_add = torch.tensor([c < m for c, m in zip(counts, limit)])
    if takeable(region, outside, may_add, tables):
        return "room"
    width = largest_square(region)
    if width < tables.gap:
        return "sliver"
    if width < PASSAGE:
        return "strip"
    return "used_up" if takeable(region, outside, every, tables) else "strip"


def worst_kind(plan, tables, learned) -> str | None:
    from ergoshort.knowledge.plausible import T, area_m2
    labels, n, outside = free_regions(plan)
    if n == 0:
        return None
    counts = np.bincount([int(r.type) for r in plan.rooms], minlength=T).tolist()
    limit = learned.maximum_for(area_m2(plan.boundary))
    kinds = {kind_of(labels == k, outside, counts, limit, tables) for k in range(1, n + 1)}
    return min(kinds, key=KINDS.index)


def main(paths) -> None:
    from ergoshort.decoding.config import CONSTRAINED
    from ergoshort.decoding.state import Tables
    from ergoshort.core.plan import read_generated
    from ergoshort.knowledge.plausible import PlausibleProgramme
    tables, learned = Tables.build(CONSTRAINED, "cpu"), PlausibleProgramme.load()
    out = {}
    for path in paths:
        records = read_generated(path)
        missed = [r for r in records if r.plan is not None and (r.error or "").startswith("uncovered")]
        shares = [float(r.error.split(":")[1].split("%")[0]) for r in missed]
        kinds = Counter(worst_kind(r.plan, tables, learned) for r in missed)
        out[path] = {"plans": len(records), "uncovered": len(missed),
                     "median_free_pct": round(float(np.median(shares)), 2) if shares else None,
                     "worst_region": {k: kinds.get(k, 0) for k in KINDS}}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__.splitlines()[3])
    main(sys.argv[1:])
