"""Best of N: several constrained draws per prompt, the rule that keeps one, and when a prompt
needs no more draws: a draw that no later draw can be ranked before (`unbeatable`) settles it,
so the draws after it are never made and the plan kept is the one all N would have given."""
from __future__ import annotations

import math
from typing import Sequence

from ..core.plan import FloorPlan, Generated
from ..knowledge.programme import Programme

SELECTIONS = ("coverage-then-ergonomic",)


def bedrooms_off(plan: FloorPlan, learned) -> int:
    """How many bedrooms `plan` has more or fewer than training plans of its size (their median,
    `PlausibleProgramme.bedrooms_for`; 0 where not learned)."""
    from ..knowledge.livability import BEDROOMS
    from ..knowledge.plausible import area_m2
    expected = learned.bedrooms_for(area_m2(plan.boundary))
    return 0 if expected is None else abs(sum(r.type in BEDROOMS for r in plan.rooms) - expected)


def meets(plan: FloorPlan, programme: Programme) -> bool:
    return programme.satisfied_by([r.type for r in plan.rooms])


def select_best(records: Sequence[Generated], rule: str = "coverage-then-ergonomic",
                programme: Programme | None = None) -> Generated:
    """One plan from several drawn for the same prompt: the first of `ranked`."""
    return ranked(records, rule, programme)[0]


def ranked(records: Sequence[Generated], rule: str = "coverage-then-ergonomic",
           programme: Programme | None = None) -> list[Generated]:
    """The records best first. Valid plans come first: with a programme, those that meet it
    before those that do not; then the plausible ones (`ergoshort.knowledge.plausible`) before the others;
    then those failing the fewest livability checks (`livability.Access.failures`: a front door
    into a private room, a private room with no way in, a room no one reaches); within that,
    the largest covered share of the boundary, ties (within 1e-9) broken by the bedrooms
    nearest to those of training plans of its size (`bedrooms_off`: a plan never wins on cost
    by dropping a room), then by the lower ergonomic cost (a plan with no cost counts as
    costlier than any with one), then by draw order. Then the invalid parsed plans, then the unparsed records, each in draw order."""
    return _in_order(records, _keys(records, rule, programme))


def _in_order(records: Sequence[Generated], keys: dict[int, tuple]) -> list[Generated]:
    """`records` in `ranked`'s order, given the ranking keys of the valid ones (`_keys`)."""
    valid = sorted(keys, key=lambda i: keys[i] + (i,))
    parsed = [i for i, r in enumerate(records) if r.plan is not None]
    rest = [i for i in parsed if i not in keys] + [i for i, r in enumerate(records) if r.plan is None]
    return [records[i] for i in valid + rest]


# the least key a plan can have: meets the programme, plausible, livable, covers all, holds the
# bedrooms plans of its size have, costs nothing
BEST_KEY = (False, False, 0, -1.0, 0, 0.0)


def unbeatable(record: Generated, rule: str = "coverage-then-ergonomic", programme: Programme | None = None) -> bool:
    """No draw after `record` can be ranked before it: it is valid and its key is the least
    there is (costs are distances, never below 0; a covered share rounds to at most 1), so
    ties go to it by draw order.

    >>> unbeatable(Generated("a", None, "missing_eos: cut off"))
    False
    """
    return _keys([record], rule, programme).get(0) == BEST_KEY


def _keys(records: Sequence[Generated], rule: str, programme: Programme | None,
          learned=None) -> dict[int, tuple]:
    """{index: ranking key} of the valid plans among `records` (`ranked`'s order, draw order
    aside); `learned`: the plausible programme (default: the shipped one, read here)."""
    if rule not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {rule!r}")
    from ..knowledge.ergonomics import ergonomic_costs
    from ..knowledge.livability import access
    from ..evaluation.metrics import plan_geometry
    from ..knowledge.plausible import PlausibleProgramme, problems
    parsed = [i for i, r in enumerate(records) if r.plan is not None]
    geo = dict(zip(parsed, plan_geometry([records[i].plan for i in parsed])))
    valid = [i for i in parsed if geo[i].valid]
    costs = dict(zip(valid, ergonomic_costs([records[i].plan for i in valid])))
    learned = learned or PlausibleProgramme.load()
    out = {}
    for i in valid:
        plan, cost = records[i].plan, costs[i].total
        out[i] = (bool(programme) and not meets(plan, programme), any(problems(plan, learned).values()),
                  access(plan).failures, -round(geo[i].coverage, 9), bedrooms_off(plan, learned), math.inf if math.isnan(cost) else cost)
    return out


class Draws:
    """Best of N over a run of `n` prompts with `samples` draws each (draw k of prompt g is item
    g * samples + k): which draws a decoder starts next (its queue: `take`, `pending`) and, as
    draws come in (`add`), the record kept for each prompt once it is settled.

    A prompt's next draw starts once its last is in and did not settle it; new prompts come
    after the prompts already begun; rows with nothing else to do start the next draws of
    prompts not yet settled, and such draws still running when their prompt settles stop
    (`unwanted`). A prompt is settled by the first draw, in draw order, that is `unbeatable`, or
    by all its draws: the record kept is the one `select_best` gives over all of them.

    >>> d = Draws(3, 2)
    >>> d.take(2), d.pending()
    ([0, 2], 3)
    >>> d.add(0, Generated("a", None, "parse")), d.take(1)
    (None, [1])
    >>> d.take(9), d.pending()
    ([4, 3, 5], 0)
    """

    def __init__(self, n: int, samples: int, rule: str = "coverage-then-ergonomic",
                 programme: Programme | None = None):
        from ..knowledge.plausible import PlausibleProgramme
        self.n, self.S, self.rule, self.programme = n, samples, rule, programme
        self.learned = PlausibleProgramme.load()     # read once, not at every draw
        self.started, self.checked = [0] * n, [0] * n
        self.got: dict[int, dict[int, Generated]] = {}
        self.keys: dict[int, dict[int, tuple]] = {}  # per prompt, the ranking keys of its valid draws checked
        self.open: set[int] = set()             # begun, not settled, with draws left to start
        self.settled: set[int] = set()
        self.flight: dict[int, set[int]] = {}   # per prompt, its draws started and not yet in
        self.stale: set[int] = set()            # draws in flight of prompts settled since `unwanted`
        self.new = 0                            # the next prompt not begun

    def pending(self) -> int:
        return len(self.open) + self.n - self.new

    def take(self, k: int) -> list[int]:
        waiting = [g for g in sorted(self.open) if not self.flight.get(g)][:k]
        out = [self._start(g) for g in waiting]
        while len(out) < k and self.new < self.n:
            self.open.add(self.new)
            self.new += 1
            out.append(self._start(self.new - 1))
        while len(out) < k and self.open:
            out += [self._start(g) for g in sorted(self.open)[:k - len(out)]]
        return out

    def unwanted(self) -> set[int]:
        """The draws in flight whose prompts were settled since the last call: a decoder may stop
        them (their results would be ignored)."""
        out, self.stale = self.stale, set()
        return out

    def _start(self, g: int) -> int:
        self.started[g] += 1
        item = g * self.S + self.started[g] - 1
        self.flight.setdefault(g, set()).add(item)
        if self.started[g] == self.S:
            self.open.discard(g)
        return item

    def add(self, item: int, record: Generated) -> Generated | None:
        """Draw `item` is in: its prompt's kept record, where this settles it; else None."""
        g, k = divmod(item, self.S)
        self.flight.get(g, set()).discard(item)
        self.stale.discard(item)
        if g in self.settled:
            return None
        got = self.got.setdefault(g, {})
        got[k] = record
        keys = self.keys.setdefault(g, {})
        while self.checked[g] in got:
            d = self.checked[g]
            self.checked[g] += 1
            key = _keys([got[d]], self.rule, self.programme, self.learned).get(0)   # each draw's once
            if key is not None:
                keys[d] = key
            if key == BEST_KEY or self.checked[g] == self.S:   # `unbeatable`, from the key it has
                self.settled.add(g)
                self.open.discard(g)
                self.stale |= self.flight.pop(g)
                drawn = self.got.pop(g)
                return _in_order([drawn[i] for i in range(self.checked[g])], self.keys.pop(g))[0]
        return None
