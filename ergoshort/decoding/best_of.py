"""Best of N: several constrained draws per prompt, the rule that keeps one, and when a prompt
needs no more draws: a draw that no later draw can be ranked before (`unbeatable`) settles it,
so the draws after it are never made and the plan kept is the one all N would have given."""
from __future__ import annotations

import heapq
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
    keys = _keys(records, rule, programme)
    valid = sorted(keys, key=lambda i: keys[i] + (i,))
    parsed = [i for i, r in enumerate(records) if r.plan is not None]
    rest = [i for i in parsed if i not in keys] + [i for i, r in enumerate(records) if r.plan is None]
    return [records[i] for i in valid + rest]


# the least key a plan can have: meets the programme, plausible, covers all, costs nothing
BEST_KEY = (False, False, -1.0, 0.0)


def unbeatable(record: Generated, rule: str = "coverage-then-ergonomic", programme: Programme | None = None) -> bool:
    """No draw after `record` can be ranked before it: it is valid and its key is the least
    there is (costs are distances, never below 0; a covered share rounds to at most 1), so
    ties go to it by draw order.

    >>> unbeatable(Generated("a", None, "missing_eos: cut off"))
    False
    """
    return _keys([record], rule, programme).get(0, ()) == BEST_KEY


def _keys(records: Sequence[Generated], rule: str, programme: Programme | None) -> dict[int, tuple]:
    """{index: ranking key} of the valid plans among `records` (`ranked`'s order, draw order aside)."""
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
    out = {}
    for i in valid:
        plan, cost = records[i].plan, costs[i].total
        out[i] = (bool(programme) and not meets(plan, programme), any(problems(plan, learned).values()),
                  -round(geo[i].coverage, 9), math.inf if math.isnan(cost) else cost)
    return out


class DrawQueue:
    """Which draws a decoder starts next, best of N's way: a prompt's draws one at a time, its
    next draw only once the last is in and did not settle it (`again`); draws of prompts already
    begun before new prompts. `groups`: each prompt's draw indices, in draw order.

    >>> q = DrawQueue([[0, 1], [2, 3], [4, 5]])
    >>> q.take(2), q.pending()
    ([0, 2], 1)
    >>> q.again(0), q.take(5), q.pending()
    (True, [1, 4], 0)
    """

    def __init__(self, groups: list[list[int]]):
        self.groups, self.drawn = groups, [0] * len(groups)
        self.new, self.ready = 0, []        # the next prompt not begun; heap of (prompt, draw) to start

    def pending(self) -> int:
        return len(self.ready) + len(self.groups) - self.new

    def take(self, k: int) -> list[int]:
        out = []
        while len(out) < k and self.ready:
            out.append(heapq.heappop(self.ready)[1])
        while len(out) < k and self.new < len(self.groups):
            out.append(self.groups[self.new][0])
            self.drawn[self.new] = 1
            self.new += 1
        return out

    def again(self, g: int) -> bool:
        """Prompt g's next draw is to be made; False where it has none left."""
        if self.drawn[g] >= len(self.groups[g]):
            return False
        heapq.heappush(self.ready, (g, self.groups[g][self.drawn[g]]))
        self.drawn[g] += 1
        return True

