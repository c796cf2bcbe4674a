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
    """One plan from several drawn for the same prompt: the first of `ranked`."""
    return ranked(records, rule, programme)[0]


def ranked(records: Sequence[Generated], rule: str = "coverage-then-ergonomic",
           programme: Programme | None = None) -> list[Generated]:
    """The records best first. Valid plans come first: with a programme, those that meet it
    before those that do not; then the plausible ones (`ergoshort.plausible`) before the others;
    within that, the largest covered share of the boundary, ties (within 1e-9) broken by the
    lower ergonomic cost (a plan with no cost counts as costlier than any with one), then by
    draw order. Then the invalid parsed plans, then the unparsed records, each in draw order."""
    if rule not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {rule!r}")
    from ..ergonomics import ergonomic_costs
    from ..metrics import plan_geometry
    from ..plausible import PlausibleProgramme, problems
    parsed = [i for i, r in enumerate(records) if r.plan is not None]
    geo = dict(zip(parsed, plan_geometry([records[i].plan for i in parsed])))
    valid = [i for i in parsed if geo[i].valid]
    costs = dict(zip(valid, ergonomic_costs([records[i].plan for i in valid])))
    learned = PlausibleProgramme.load()

    def key(i):
        plan, cost = records[i].plan, costs[i].total
        return (bool(programme) and not meets(plan, programme), any(problems(plan, learned).values()),
                -round(geo[i].coverage, 9), math.inf if math.isnan(cost) else cost, i)
    rest = [i for i in parsed if i not in costs] + [i for i in range(len(records)) if i not in geo]
    return [records[i] for i in sorted(valid, key=key) + rest]
