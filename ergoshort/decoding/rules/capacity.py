"""Capacity rules: which room types still fit in what a plan has free, and the end rule.

A type fits free cells that hold at least its minimum area in one connected region and a free
square of its minimum width. A new room may only be of a type that fits; the plan may end (EOS)
only when no type fits (what is left could not hold the smallest room). The required rooms (kitchen,
bathroom, a sleeping room) are groups of types; a plan lacks a group while it has no room of it.
What these rules work out from a row's free cells is kept in a `Memo` until the cells change
(a room closes or is given back): most steps change nothing.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..grid import any_cell, grown, holds_rectangles, holds_square, large_regions, windowed
from ..state import DecodeState, Tables


def types_that_fit(free: torch.Tensor, tables: Tables) -> torch.Tensor:
    """(n, room types): free cells (n, y, x) hold a room of the type: one connected region with
    at least its minimum area and a free square of its minimum width. The end rule is that none
    fits."""
    free = windowed(free)
    regions = large_regions(free, int(tables.min_area.min()))
    out = torch.zeros(len(free), len(tables.min_area), dtype=torch.bool, device=free.device)
    # most rows' free cells are one region, asked as they are; a row whose free space is split
    # asks each region that could hold a room apart
    whole = [r for r, rs in enumerate(regions) if len(rs) == 1 and rs[0][0] is None]
    if whole:
        area = torch.tensor([regions[r][0][1] for r in whole], device=free.device)
        out[whole] = (area[:, None] >= tables.min_area[None]) & squares_that_fit(free[whole], tables)
    split = [(r, m, a) for r in sorted(set(range(len(free))) - set(whole)) for m, a in regions[r]]
    if split:
        masks = torch.from_numpy(np.stack([m for _, m, _ in split])).to(free.device)
        area = torch.tensor([a for _, _, a in split], device=free.device)
        fit = (area[:, None] >= tables.min_area[None]) & squares_that_fit(masks, tables)
        for (r, _, _), f in zip(split, fit):
            out[r] |= f
    return out


def squares_that_fit(free: torch.Tensor, tables: Tables) -> torch.Tensor:
    """(n, room types): free cells (n, y, x) hold a free square of the type's minimum width."""
    min_width = tables.min_width
    out = torch.ones(len(free), len(min_width), dtype=torch.bool, device=free.device)
    widths = sorted(set(min_width.tolist()))
    # a row that holds the widest square holds every smaller one; the others grow their squares
    # through the widths in turn and drop out at the first they do not hold
    todo = (~holds_square(free, widths[-1])).nonzero().squeeze(1)
    e, size = free[todo], 1
    for w in widths[:-1]:
        if todo.numel() == 0:
            break
        while size < w:
            t = min(size, w - size)
            e = grown(e, t)
            size += t
        held = any_cell(e, (1, 2))
        out[todo[~held][:, None], (min_width >= w).nonzero().squeeze(1)[None]] = False
        todo, e = todo[held], e[held]
    out[todo[:, None], (min_width == widths[-1]).nonzero().squeeze(1)[None]] = False
    return out


def lacking_groups(counts: torch.Tensor, tables: Tables) -> torch.Tensor:
    """(n, required groups): the groups that room counts (n, types) have no room of."""
    return (counts @ tables.required.T) < 1


def lacking_types(counts: torch.Tensor, tables: Tables) -> torch.Tensor:
    """(n, room types): the types of the required groups that `counts` (n, types) lack."""
    return (lacking_groups(counts, tables).long() @ tables.required) > 0


def rectangle_groups(free: torch.Tensor, tables: Tables) -> torch.Tensor:
    """(n, groups): the required groups with a type that has a free rectangle of its minimum
    width and area in `free` (n, y, x); the programme's groups are left False. Only the
    required types of those groups are looked for."""
    soft = tables.groups[~tables.group_strict].any(0)
    types = (tables.required.any(0) & soft).nonzero().squeeze(1)
    fit = torch.zeros(free.shape[0], tables.min_area.shape[0], dtype=torch.long, device=free.device)
    if types.numel():
        fit[:, types] = holds_rectangles(free, tables.min_width[types].tolist(), tables.min_area[types].tolist()).long()
    return ((fit @ tables.groups.T) > 0) & ~tables.group_strict[None]


@dataclass
class Memo:
    """Per row, what was worked out from its free cells: the types that fit now (`fit_now`),
    with the room closing this step taken (`fit_closing`), the required groups with a free
    rectangle (`rect_now`), and the start points of a row whose next token is a start's y."""
    fit_now: dict = field(default_factory=dict)
    fit_closing: dict = field(default_factory=dict)
    rect_now: dict = field(default_factory=dict)
    starts: dict = field(default_factory=dict)

    def free_changed(self, r: int) -> None:
        self.fit_now.pop(r, None)
        self.rect_now.pop(r, None)

    def room_closed(self, r: int) -> None:
        """Row r's room closed: what fits now is what fitted with it taken."""
        self.free_changed(r)
        if r in self.fit_closing:
            self.fit_now[r] = self.fit_closing[r]

    def keep_rows(self, idx: list[int]) -> None:
        """Rows `idx` become rows 0, 1, ... (the decoder dropped the others)."""
        new = {old: i for i, old in enumerate(idx)}
        for name in ("fit_now", "fit_closing", "rect_now", "starts"):
            table = getattr(self, name)
            setattr(self, name, {new[r]: v for r, v in table.items() if r in new})

    def forget(self, r: int) -> None:
        self.free_changed(r)
        self.starts.pop(r, None)


def fits(state: DecodeState, memo: Memo, rows: torch.Tensor, close_interior: dict | None = None) -> torch.Tensor:
    """(n, room types): `types_that_fit` of what `rows` have free; with `close_interior`, less
    the room each is closing now, where it has one."""
    keys = [(r, close_interior is not None and r in close_interior) for r in rows.tolist()]
    table = lambda closing: memo.fit_closing if closing else memo.fit_now
    todo = [k for k in keys if table(k[1]).get(k[0]) is None]
    if todo:
        free = state.free[torch.tensor([r for r, _ in todo], device=state.free.device)]
        for i, (r, closing) in enumerate(todo):
            if closing:
                free[i] &= ~close_interior[r]
        for (r, closing), fit in zip(todo, types_that_fit(free, state.tables)):
            table(closing)[r] = fit
    return torch.stack([table(closing)[r] for r, closing in keys])


def rectangles_now(state: DecodeState, memo: Memo, rows: torch.Tensor) -> torch.Tensor:
    """`rectangle_groups` of what `rows` have free, worked out once per free state."""
    todo = [r for r in rows.tolist() if r not in memo.rect_now]
    if todo:
        fit = rectangle_groups(state.free[torch.tensor(todo, device=state.free.device)], state.tables)
        memo.rect_now.update(zip(todo, fit))
    return torch.stack([memo.rect_now[r] for r in rows.tolist()])


def leaves_room_for_missing(state: DecodeState, memo: Memo, rows: torch.Tensor, interior: torch.Tensor) -> torch.Tensor:
    """(n,) for rows about to close a room of `interior` (n, y, x): every group still missing
    after it keeps a type that fits in what it leaves free. A programme's minimum always binds;
    a required or always-there room (`reserve`, `keep_always`) only where it fitted before this
    room, and a required room that had a free rectangle of its size keeps one."""
    tables = state.tables
    n = len(rows)
    ok = torch.ones(n, dtype=torch.bool, device=interior.device)
    counts = state.counts[rows].clone()
    counts[torch.arange(n, device=counts.device), state.path.room_type[rows]] += 1
    missing = (counts @ tables.groups.T) < tables.group_min[None]          # (n, groups)
    need = missing.any(1)
    if not need.any():
        return ok
    sel, missing = need.nonzero().squeeze(1), missing[need]
    left_free = state.free[rows[sel]] & ~interior[sel]
    fit = types_that_fit(left_free, tables)
    memo.fit_closing.update(zip(rows[sel].tolist(), fit))
    after = (fit.long() @ tables.groups.T) > 0
    binding = missing & tables.group_strict[None]
    soft = missing & ~tables.group_strict[None]
    if soft.any():
        binding |= soft & ((fits(state, memo, rows[sel]).long() @ tables.groups.T) > 0)
        held = soft & rectangles_now(state, memo, rows[sel])
        if held.any():
            h = held.any(1).nonzero().squeeze(1)
            after[h] &= ~held[h] | rectangle_groups(left_free[h], tables)
    ok[sel] = ~(binding & ~after).any(1)
    return ok
