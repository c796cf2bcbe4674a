"""Best of N: several constrained draws per prompt, and the rule that keeps one."""
from __future__ import annotations

import math
from typing import Sequence

from ..plan import FloorPlan, Generated
from ..programme import Programme

SELECTIONS = ("coverage-then-ergonomic",)


def meets(plan: FloorPlan, programme: Programme) -> bool:
    return programme.satisfied_by([r.type for r in plan.rooms])


def select_best(records: Sequence[Generated], rule: str = "coverage-then-ergonomic",
                programme: Programme | None = None) -> Generated:
    """One plan from several drawn for the same prompt: among the valid ones (with a programme,
    the valid ones that meet it, if any do; then the plausible ones, `ergoshort.plausible`, if
    any are), the largest covered share of the boundary, ties (within 1e-9) broken by the lower
    ergonomic cost (a plan with no cost counts as costlier than any with one), then by draw
    order. With no valid plan, the first parsed one, else the first
    record."""
    if rule not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {rule!r}")
    from ..ergonomics import ergonomic_costs
    from ..metrics import plan_geometry
    from ..plausible import PlausibleProgramme, problems
    parsed = [(i, r.plan) for i, r in enumerate(records) if r.plan is not None]
    if not parsed:
        return records[0]
    geo = plan_geometry([p for _, p in parsed])
    valid = [(i, p, g) for (i, p), g in zip(parsed, geo) if g.valid]
    if not valid:
        return records[parsed[0][0]]
    if programme:
        valid = [v for v in valid if meets(v[1], programme)] or valid
    learned = PlausibleProgramme.load()
    valid = [v for v in valid if not any(problems(v[1], learned).values())] or valid
    costs = ergonomic_costs([p for _, p, _ in valid])
    key = lambda k: (-round(valid[k][2].coverage, 9), math.inf if math.isnan(costs[k].total) else costs[k].total, k)
    best = min(range(len(valid)), key=key)
    return records[valid[best][0]]
