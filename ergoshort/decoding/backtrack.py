"""The retry and give-back policy, in one place: what happens to a row that is stuck, and to a
plan that would end lacking a required or an always-there room. The only writer of `RetryMemory`.

- Rollback: a stuck room is dropped (back to the end of the previous room); its start point and
  its near neighbours are forbidden, and its type is not preferred next (another type may come
  first), unless the plan lacks its type (`plausible.keeps_type`): then it is retried as that
  type, elsewhere, up to `KEEP_TRIES` times. A row has `max_retries` rollbacks; after that its plan ends where it stands.
- Rectangle retry: a lacking required room that got stuck after rooms were given back for it is
  retried as a rectangle (`rules/rectangle.py`).
- Last try (`last_try`): a row out of retries that can give no rooms back (best of N's draws)
  and still lacks a required room of a type that fits gets one more try, that room first, as a
  rectangle; if that sticks too, the plan ends.
- Giving back (`backtrack` rooms in all): a plan about to end (EOS) lacking a required room or
  an always-there one (the living room) drops its last rooms, as few as make a place where every
  lacking group has a type that fits (else where the required ones do), never back to a point it
  went back to before; it then writes its lacking rooms first (the required ones before the
  living room), with a retry for them. It never ends worse than the best plan it had (`score`):
  the loop keeps that one.
- Growing (`tile`): a room about to close, or the plan's last room when it ends, that leaves
  leftovers beside it no room can take is dropped and written again as one outline with them
  (`rules/tiling.py`); where it cannot take them, a room before it that they border is, and the
  rooms after it are written again as they were; so is a region a plan ending lacking nothing
  would leave free, where a last room there would have a narrow space. The tokens are forced,
  then the room closes (`force_rooms`).
- Winding down: a row down to its last iterations makes no more rollbacks and gives no more
  rooms back (`wind_down`), keeping them for its last region.
- Last regions (`last_region`): a plan about to end writes each free region a plausible room
  takes as a room of its own (`rules/last_room.py`), forced the same way.
"""
from __future__ import annotations

import torch

from .. import tokens as tk
from .grid import N
from .masks import StepMasks
from .rules import tiling
from .rules.capacity import Memo, fits, lacking_groups, lacking_types, types_that_fit
from .rules.last_room import last_room_tokens
from .rules.plausible import below_counts, keeps_type
from .rules.rectangle import writing_lacking
from .state import CLOSE, CLOSE_LAST, DecodeState, advance, always_groups

# a row that gives rooms back has at least this many rollbacks left for the lacking rooms
RETRIES_ON_GIVE_BACK = 1
# a retry one unit off a stuck start fails alike: the start and these offsets are forbidden
FORBIDDEN_OFFSETS = range(-2, 3)
# a stuck room of a type the plan lacks is retried with its type this many times, elsewhere
KEEP_TRIES = 2


def rooms_closed(state: DecodeState, rows: list[int]) -> None:
    """A closed room ends what the policy kept for the room before it."""
    for r in rows:
        state.retry.banned[r] = False
        state.retry.given_type[r] = False
        state.retry.kept_tries[r] = 0
        state.retry.rectangle[r] = False


def advance_rows(state: DecodeState, memo: Memo, step: StepMasks, tok: torch.Tensor) -> None:
    """Every row takes its chosen token; a room that closes ends what the memo and the policy
    kept for the free cells and the room before it."""
    ends = (tk.is_room_type(tok) | (tok == tk.EOS)).tolist()
    for r, forced in enumerate(state.retry.forced):
        if forced and (forced[0] == int(tok[r]) or (forced[0] in (CLOSE, CLOSE_LAST) and ends[r])):
            forced.pop(0)
    closed = advance(state, tok, step.close_interior)
    for r in closed:
        memo.room_closed(r)
    rooms_closed(state, closed)


def last_rooms_reserve(config) -> int:
    """Iterations a row keeps for the end of its plan: the room it is writing and one last
    region, each of the most vertices a room may have."""
    return 2 * (2 * config.max_vertices + 2)


def wind_down(state: DecodeState, iterations_left: torch.Tensor) -> torch.Tensor:
    """Rows down to their last iterations (`last_rooms_reserve`) make no more rollbacks and
    give no more rooms back, so that a plan that spent its iterations on retries still ends with
    its free region written as its last room, not cut off where it stood. Returns those rows (B,)."""
    late = iterations_left <= last_rooms_reserve(state.tables.config)
    state.retry.retries_left[late] = 0
    state.retry.backtrack_left[late] = 0
    return late


def force_rooms(state: DecodeState, step: StepMasks) -> None:
    """Rows writing rooms of the tiling rules (a grown room and those written again after it, a
    last region): the next of their tokens is the one allowed; where the last outline ends, the
    room closes (a type or EOS, as the masks allow). A room that cannot close where its forced
    outline ends is stuck, like any room."""
    for r, forced in enumerate(state.retry.forced):
        if not forced:
            continue
        close = forced[0] in (CLOSE, CLOSE_LAST)
        ends_room = close or (bool(tk.is_room_type(forced[0])) and bool(state.path.in_room[r]))
        if ends_room and not bool(step.closable[r]):
            forced.clear()
            step.stuck[r] = True
        elif close:
            step.ok[r, tk.COORD_BASE:] = False
        else:
            step.ok[r] = False
            step.ok[r, forced[0]] = True
            step.stuck[r] = False


def forced_room(state: DecodeState, r: int) -> bool:
    """Row r is writing a room of the tiling rules and has not reached its close."""
    forced = state.retry.forced[r]
    return bool(forced) and forced[0] not in (CLOSE, CLOSE_LAST)


def grow_rooms(state: DecodeState, memo: Memo, step: StepMasks, tok: torch.Tensor,
               remaining: torch.Tensor, written=None) -> dict[int, tuple[int, int]]:
    """Rows whose chosen token closes their room, or ends the plan after it, where that room
    leaves leftovers beside it that no room can take drop the room and write it again, grown
    (`tiling.grown_outline`); where it cannot take them, a room before it grows into them
    (`tiling.grown_neighbour`; `written(r)`: the tokens of each room in row r's sequence, None:
    none does). Returns {row: (its first forced token, rooms written again, the one closing
    counted)}; the rest is forced in the steps that follow."""
    if not state.tables.config.tile:
        return {}
    ends = (tk.is_room_type(tok) | (tok == tk.EOS)) & ~state.done
    out = {}
    for r in (ends & (state.path.in_room | (tok == tk.EOS))).nonzero().squeeze(1).tolist():
        closing = bool(state.path.in_room[r])
        if state.retry.forced[r] or (closing and r not in step.close_interior) or not (closing or state.history[r]):
            continue
        rooms = [(interior, t) for interior, t, _ in state.history[r]]
        if closing:
            rooms.append((step.close_interior[r], int(state.path.room_type[r])))
        found = _grown(state, r, rooms, closing, written, int(remaining[r]), bool(tok[r] == tk.EOS))
        if found is None:
            continue
        i, tokens = found
        if closing:
            leave_room(state, memo, step, torch.tensor([r], device=state.free.device))
        if len(state.history[r]) > i:
            state.drop_rooms(r, len(state.history[r]) - i)
            memo.free_changed(r)
        state.retry.forced[r] = tokens
        state.retry.rolled_back[r] += 1             # the room is written again: a rollback of sorts
        out[r] = (tokens[0], len(rooms) - i)
    return out


def _grown(state: DecodeState, r: int, rooms: list, closing: bool, written, remaining: int, ending: bool):
    """(index in `rooms` of the room that grows, the tokens from it on) for row r, whose last
    room leaves leftovers no room can take, or whose plan is `ending` with a region a last room
    would take only with a narrow space; None where there are none or no room takes them."""
    interior, t = rooms[-1]
    own = interior.cpu().numpy()
    extra = tiling.leftovers_of(state, r, t, own, not closing)
    if extra is None:
        tokens = written(r) if ending and written is not None else None
        if tokens is None or len(tokens) != len(rooms):
            return None
        free, counts = state.free[r], state.counts[r].clone()
        if closing:
            free, counts[t] = free & ~interior, counts[t] + 1
        for region in tiling.narrow_last_regions(state, free, counts):
            found = tiling.grown_room_of(state, rooms, tokens, region, remaining, len(rooms) - 1, len(rooms))
            if found is not None:
                return found
        return None
    outline = tiling.grown_outline(state, own, extra, remaining)
    if outline is not None:
        return len(rooms) - 1, tiling.room_tokens(t, outline) + [CLOSE]
    if written is None:
        return None
    return tiling.grown_neighbour(state, r, rooms, written(r), extra, remaining)


def last_rooms(state: DecodeState, step: StepMasks, tok: torch.Tensor, logits: torch.Tensor,
               remaining: torch.Tensor, late: torch.Tensor | None = None, lacking: bool = True) -> torch.Tensor:
    """Rows about to end (EOS), and `late` rows (`wind_down`) about to start a room, whose free
    cells, the room they close now taken, are one region a plausible room takes write it as their
    last room: their token becomes its type, the rest is forced in the steps that follow
    (`force_rooms`). A late row's new room would spend the iterations its last region needs.
    `lacking` False leaves out the rows whose plan lacks a required room, and regions with a
    narrow space: the give-back, which comes between the two calls, lets the model write those; a
    living room it lacks is the last region's to take, before any room is given back for it."""
    if not state.tables.config.last_region:
        return tok
    ending = tok == tk.EOS
    if late is not None:
        ending = ending | (late & tk.is_room_type(tok))
    ending = (ending & ~state.done).nonzero().squeeze(1).tolist()
    for r in ending:
        if forced_room(state, r):
            continue
        free, counts = state.free[r], state.counts[r].clone()
        if state.path.in_room[r]:
            if r not in step.close_interior:
                continue
            free = free & ~step.close_interior[r]
            counts[state.path.room_type[r]] += 1
        if not bool(free.any()) or (not lacking and bool(lacking_types(counts[None], state.tables).any())):
            continue
        tokens = last_room_tokens(state, r, free, logits[r], counts, int(remaining[r]), clean=not lacking)
        if tokens:
            tok = tok.clone()
            tok[r] = tokens[0]
            state.retry.forced[r] = tokens
    return tok


def leave_room(state: DecodeState, memo: Memo, step: StepMasks, rows: torch.Tensor) -> None:
    state.path.leave(rows)
    for r in rows.tolist():
        state.retry.forced[r] = []
    step.leave(rows)
    for r in rows.tolist():
        memo.starts.pop(r, None)


def rollback(state: DecodeState, memo: Memo, step: StepMasks, rows: torch.Tensor) -> torch.Tensor:
    """Drop the room being written in `rows` and forbid its start. Returns, per row, whether it
    may go on (a retry left, or the last try)."""
    if rows.numel() == 0:
        return torch.zeros(0, dtype=torch.bool, device=state.free.device)
    p, retry = state.path, state.retry
    started = rows[p.n_coord[rows] >= 2]
    for d in FORBIDDEN_OFFSETS:
        retry.forbidden[started, (p.first_y[started] + d).clamp(0, N - 1), p.first_x[started]] = True
        retry.forbidden[started, p.first_y[started], (p.first_x[started] + d).clamp(0, N - 1)] = True
    lacking_room = writing_lacking(state, rows)
    t = p.room_type[rows]
    keep = keeps_type(state, rows) & (retry.kept_tries[rows, t] < KEEP_TRIES)
    retry.kept_tries[rows[keep], t[keep]] += 1
    ban = rows[~keep]
    was_rectangle = retry.rectangle[rows] & lacking_room
    leave_room(state, memo, step, rows)
    retry.rolled_back[rows] += 1
    retry.rectangle[rows] |= retry.lacking_first[rows] & lacking_room
    retry.banned[ban, p.room_type[ban]] = True
    retry.retries_left[rows] -= 1
    left = retry.retries_left[rows] >= 0
    last = ~left & ~was_rectangle & (retry.backtrack_left[rows] == 0) & state.tables.config.last_try
    if bool(last.any()):
        lacking = lacking_types(state.counts[rows], state.tables) & fits(state, memo, rows)
        last &= lacking.any(1)
        retry.rectangle[rows[last]] = retry.lacking_first[rows[last]] = True
        retry.retries_left[rows[last]] = 0
        left |= last
    return left


def score(state: DecodeState, step: StepMasks, r: int) -> tuple[int, int, int]:
    """Row r's plan as it would end now (the room being written closing, where it can):
    (required groups met, always-there types met, cells covered)."""
    counts, free = state.counts[r].clone(), state.free[r]
    if state.path.in_room[r] and r in step.close_interior:
        counts[state.path.room_type[r]] += 1
        free = free & ~step.close_interior[r]
    always = int((state.tables.always & (counts > 0)).sum())
    return int((~lacking_groups(counts[None], state.tables)[0]).sum()), always, int(state.area[r] - free.sum())


def give_back_depth(state: DecodeState, r: int) -> int:
    """How many rooms row r gives back (the room being written counts as one), 0 for none: the
    fewest that free a place where each required group it would then lack has a type that fits,
    and each always-there room it lacks (the living room) too; where no depth frees all of
    those, the fewest that free the required groups alone."""
    tables = state.tables
    current = int(state.path.in_room[r])
    counts = state.counts[r].clone()
    if current:
        counts[state.path.room_type[r]] += 1       # EOS would close the room being written
    for groups in _give_back_groups(tables):
        if bool(((counts[None] @ groups.T) < 1).any()):
            d = _freeing_depth(state, r, current, groups)
            if d:
                return d
    return 0


def _give_back_groups(tables) -> list[torch.Tensor]:
    """What a plan gives rooms back for, most first, each (G, T): its required groups and its
    always-there rooms (the living room), then the required groups alone."""
    always = always_groups(tables.always)
    return [torch.cat([tables.required, always]), tables.required] if len(always) else [tables.required]


def _freeing_depth(state: DecodeState, r: int, current: int, groups: torch.Tensor) -> int:
    """The fewest rooms row r gives back for a place where each of `groups` (G, T) it would
    then lack has a type that fits and is below its count limit; 0 where none within its
    give-back budget does."""
    tables = state.tables
    counts = state.counts[r].clone()
    free, hist = state.free[r].clone(), state.history[r]
    for d in range(1, int(state.retry.backtrack_left[r]) + 1):
        j = d - current                              # closed rooms dropped
        if j > len(hist):
            break
        if j >= 1:
            interior, t, _ = hist[-j]
            free |= interior
            counts[t] -= 1
        if state.point(r, j) in state.retry.tried[r]:
            continue                                 # it would write the same again
        # a type at its count (a child room in a small flat) would not be written there
        fit = (((types_that_fit(free[None], tables) & below_counts(state, r, counts)).long() @ groups.T) > 0)[0]
        if bool(fit[(counts @ groups.T) < 1].all()):
            return d
    return 0


def give_back(state: DecodeState, memo: Memo, step: StepMasks, rows: torch.Tensor):
    """Rows about to end (EOS) that would lack a required or an always-there room give their last
    rooms back.
    Returns (rooms given back per row, rows whose plan as it would have ended is their best so
    far: the caller keeps it)."""
    dev = state.free.device
    depth = torch.tensor([give_back_depth(state, r) for r in rows.tolist()], dtype=torch.long, device=dev)
    best = torch.zeros(len(rows), dtype=torch.bool, device=dev)
    retry = state.retry
    for i, (r, d) in enumerate(zip(rows.tolist(), depth.tolist())):
        if d == 0:
            continue
        now = score(state, step, r)
        if now > retry.best_kept[r]:
            retry.best_kept[r], best[i] = now, True
        in_room = bool(state.path.in_room[r])
        last = int(state.path.room_type[r]) if in_room else state.history[r][-1][1]
        closed = d - int(in_room)
        retry.tried[r].add(state.point(r, closed))
        if in_room:
            leave_room(state, memo, step, torch.tensor([r], device=dev))
        memo.free_changed(r)
        state.drop_rooms(r, closed)
        # the last room given back comes later, not next (a greedy decoder would write it
        # again, the same), where another lacking type can come first
        retry.banned[r] = False
        retry.given_type[r] = False
        lacking = lacking_types(state.counts[r][None], state.tables)[0]
        if lacking.sum() > int(lacking[last]):
            retry.given_type[r, last] = True
        retry.lacking_first[r] = True
        retry.rectangle[r] = False
        retry.retries_left[r] = max(int(retry.retries_left[r]), RETRIES_ON_GIVE_BACK)
        retry.backtrack_left[r] -= d
        retry.given_back[r] += d
    return depth, best
