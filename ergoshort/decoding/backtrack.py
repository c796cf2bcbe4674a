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

from dataclasses import dataclass

import torch

from ..core import tokens as tk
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


def late_rows(state: DecodeState, iterations_left: torch.Tensor) -> torch.Tensor:
    """(B,) rows down to their last iterations (`last_rooms_reserve`): they make no more
    rollbacks and give no more rooms back (`wind_down`), so that a plan that spent its
    iterations on retries still ends with its free region written as its last room."""
    return iterations_left <= last_rooms_reserve(state.tables.config)


def wind_down(state: DecodeState, late: torch.Tensor) -> None:
    state.retry.retries_left[late] = 0
    state.retry.backtrack_left[late] = 0


@dataclass
class Forced:
    """What rows writing rooms of the tiling rules may do next (`forced_tokens`)."""
    only: dict                      # {row: the one token allowed}
    close: list                     # rows whose forced outline ends here: the room closes
    stuck: list                     # rows whose room cannot close where its outline ends


def forced_tokens(state: DecodeState, step: StepMasks) -> Forced:
    """Rows writing rooms of the tiling rules (a grown room and those written again after it, a
    last region): the next of their tokens is the one allowed; where the last outline ends, the
    room closes (a type or EOS, as the masks allow). A room that cannot close where its forced
    outline ends is stuck, like any room (and its forced tokens go)."""
    out = Forced({}, [], [])
    for r, forced in enumerate(state.retry.forced):
        if not forced:
            continue
        close = forced[0] in (CLOSE, CLOSE_LAST)
        ends_room = close or (bool(tk.is_room_type(forced[0])) and bool(state.path.in_room[r]))
        if ends_room and not bool(step.closable[r]):
            out.stuck.append(r)
        elif close:
            out.close.append(r)
        else:
            out.only[r] = forced[0]
    return out


def forced_room(state: DecodeState, r: int) -> bool:
    """Row r is writing a room of the tiling rules and has not reached its close."""
    forced = state.retry.forced[r]
    return bool(forced) and forced[0] not in (CLOSE, CLOSE_LAST)


def grown_rooms(state: DecodeState, step: StepMasks, tok: torch.Tensor, remaining: torch.Tensor,
                written=None) -> dict[int, tuple[int, list]]:
    """Rows whose chosen token closes their room, or ends the plan after it, where that room
    leaves leftovers beside it that no room can take drop the room and write it again, grown
    (`tiling.grown_outline`); where it cannot take them, a room before it grows into them
    (`tiling.grown_neighbour`; `written(r)`: the tokens of each room in row r's sequence, None:
    none does). Returns {row: (rooms it goes back, the one closing counted; the tokens written
    from there, forced in the steps that follow)}. Reads the state, writes none of it."""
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
        if found is not None:
            out[r] = (len(rooms) - found[0], found[1])
    return out


@dataclass
class Regrown:
    """After `rows` went back to write a room again, grown: a rollback of sorts."""
    rows: list

    def apply(self, state: DecodeState, memo: Memo) -> None:
        for r in self.rows:
            state.retry.rolled_back[r] += 1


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
               remaining: torch.Tensor, late: torch.Tensor | None = None, lacking: bool = True) -> dict[int, list]:
    """Rows about to end (EOS), and `late` rows (`late_rows`) about to start a room, whose free
    cells, the room they close now taken, are one region a plausible room takes write it as their
    last room: {row: its tokens}, the first replacing the chosen token, the rest forced in the
    steps that follow. A late row's new room would spend the iterations its last region needs.
    `lacking` False leaves out the rows whose plan lacks a required room, and regions with a
    narrow space: the give-back, which comes between the two calls, lets the model write those; a
    living room it lacks is the last region's to take, before any room is given back for it."""
    if not state.tables.config.last_region:
        return {}
    ending = tok == tk.EOS
    if late is not None:
        ending = ending | (late & tk.is_room_type(tok))
    out = {}
    for r in (ending & ~state.done).nonzero().squeeze(1).tolist():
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
            out[r] = tokens
    return out


@dataclass
class RolledBack:
    """What a rollback of `rows` (stuck in their rooms) decided while they were still in them;
    `apply`, once they left, writes it into the retry memory."""
    rows: torch.Tensor
    started: torch.Tensor           # the rows that had written a start point, and that point
    first_x: torch.Tensor
    first_y: torch.Tensor
    keep: torch.Tensor              # retried with the same type
    lacking_room: torch.Tensor
    was_rectangle: torch.Tensor

    @classmethod
    def of(cls, state: DecodeState, rows: torch.Tensor) -> "RolledBack":
        p, retry = state.path, state.retry
        started = rows[p.n_coord[rows] >= 2]
        lacking_room = writing_lacking(state, rows)
        t = p.room_type[rows]
        keep = keeps_type(state, rows) & (retry.kept_tries[rows, t] < KEEP_TRIES)
        return cls(rows, started, p.first_x[started], p.first_y[started], keep, lacking_room,
                   retry.rectangle[rows] & lacking_room)

    def apply(self, state: DecodeState, memo: Memo) -> None:
        """The start point and its near neighbours forbidden, the type banned or its retry
        counted, a retry spent; a row out of retries that can give no rooms back may have its
        last try (the lacking room first, as a rectangle)."""
        rows, retry, t = self.rows, state.retry, state.path.room_type[self.rows]
        s, fx, fy = self.started, self.first_x, self.first_y
        for d in FORBIDDEN_OFFSETS:
            retry.forbidden[s, (fy + d).clamp(0, N - 1), fx] = True
            retry.forbidden[s, fy, (fx + d).clamp(0, N - 1)] = True
        retry.kept_tries[rows[self.keep], t[self.keep]] += 1
        ban = rows[~self.keep]
        retry.rolled_back[rows] += 1
        retry.rectangle[rows] |= retry.lacking_first[rows] & self.lacking_room
        retry.banned[ban, state.path.room_type[ban]] = True
        retry.retries_left[rows] -= 1
        last = (retry.retries_left[rows] < 0) & ~self.was_rectangle & (retry.backtrack_left[rows] == 0) \
            & state.tables.config.last_try
        if bool(last.any()):
            lacking = lacking_types(state.counts[rows], state.tables) & fits(state, memo, rows)
            last &= lacking.any(1)
            retry.rectangle[rows[last]] = retry.lacking_first[rows[last]] = True
            retry.retries_left[rows[last]] = 0


def may_go_on(state: DecodeState, rows: torch.Tensor) -> torch.Tensor:
    """(n,) rolled-back rows that may go on: a retry left, or the last try."""
    return state.retry.retries_left[rows] >= 0


def rollback(state: DecodeState, memo: Memo, step: StepMasks, rows: torch.Tensor) -> torch.Tensor:
    """Drop the room being written in `rows` (by hand: the stepper's way; the loop goes through
    its stages) and forbid its start. Returns, per row, whether it may go on."""
    if rows.numel() == 0:
        return torch.zeros(0, dtype=torch.bool, device=state.free.device)
    note = RolledBack.of(state, rows)
    for r in rows.tolist():
        rewind(state, memo, step, r, 1)
    note.apply(state, memo)
    return may_go_on(state, rows)


def rewind(state: DecodeState, memo: Memo, step: StepMasks, r: int, rooms: int) -> None:
    """Row r's decoding state back to before its last `rooms` rooms (the one being written
    counts), with what the memo and the step's masks knew of them."""
    in_room = bool(state.path.in_room[r])
    closed = state.rewind(r, rooms)
    if in_room:
        step.leave(torch.tensor([r], device=state.free.device))
        memo.starts.pop(r, None)
    if closed:
        memo.free_changed(r)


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


@dataclass
class GivenBack:
    """What giving rooms back decided for `rows` before they went back; `apply`, once they
    went back, writes it into the retry memory."""
    rows: list
    depth: list
    best: list                      # this plan, as it would end, is the row's best so far ...
    scores: list                    # ... by this score
    points: list                    # where each goes back to
    last: list                      # the type of the last room each gives back

    @classmethod
    def of(cls, state: DecodeState, step: StepMasks, rows: list[int]) -> "GivenBack":
        """For `rows`, about to end (EOS) lacking a required or an always-there room, that give
        rooms back (`give_back_depth` > 0)."""
        note = cls([], [], [], [], [], [])
        for r in rows:
            d = give_back_depth(state, r)
            if d == 0:
                continue
            now = score(state, step, r)
            in_room = bool(state.path.in_room[r])
            note.rows.append(r)
            note.depth.append(d)
            note.scores.append(now)
            note.best.append(now > state.retry.best_kept[r])
            note.points.append(state.point(r, d - int(in_room)))
            note.last.append(int(state.path.room_type[r]) if in_room else state.history[r][-1][1])
        return note

    def apply(self, state: DecodeState, memo: Memo) -> None:
        """The point gone back to is not gone back to again; the row writes its lacking rooms
        first (the last room given back later, not next: a greedy decoder would write it again,
        the same, where another lacking type can come first), with a retry for them."""
        retry = state.retry
        for r, d, best, now, point, last in zip(self.rows, self.depth, self.best, self.scores, self.points, self.last):
            if best:
                retry.best_kept[r] = now
            retry.tried[r].add(point)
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


def give_back(state: DecodeState, memo: Memo, step: StepMasks, rows: torch.Tensor):
    """Rows about to end (EOS) that would lack a required or an always-there room give their last
    rooms back (by hand: the stepper's way; the loop goes through its stages).
    Returns (rooms given back per row, rows whose plan as it would have ended is their best so
    far: the caller keeps it)."""
    dev = state.free.device
    note = GivenBack.of(state, step, rows.tolist())
    for r, d in zip(note.rows, note.depth):
        rewind(state, memo, step, r, d)
    note.apply(state, memo)
    depth = dict(zip(note.rows, note.depth))
    best = dict(zip(note.rows, note.best))
    return (torch.tensor([depth.get(r, 0) for r in rows.tolist()], dtype=torch.long, device=dev),
            torch.tensor([best.get(r, False) for r in rows.tolist()], dtype=torch.bool, device=dev))
