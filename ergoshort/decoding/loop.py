"""The constrained decoding loop. Each step runs the stages (`stages.STAGES`: the rules' masks,
the retry policy, the sampler, the tiling rules' and the give-back's edits) and applies what they
return, then advances (state, sequences, cache). At most `width` rows are in flight:
when rows finish, the next prompts take their places (their prompts run through the model, their
state starts afresh, their cache rows are written over), so that a batch does not wait, mostly
empty, for its slowest plan.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import torch

from ..core import tokens as tk
from . import backtrack
from .cache import RowCache, left_padded, step
from .config import DecoderConfig
from .masks import between_rooms
from .rules.capacity import Memo
from .sampling import choose, draw_keys, uniform
from .stages import STAGES, Draw, Rewind, View, apply_to_state
from .state import CLOSE_LAST, DecodeState, Tables, rows_kept


@dataclass
class Rows:
    """The rows in flight, and the one owner of what a rewind must restore: each row's decoding
    state (`state`), what was worked out from it (`memo`), its sequence and the logits that
    chose each of its rooms."""
    state: DecodeState
    memo: Memo
    slot: list                      # the prompt each row is decoding
    seqs: list                      # its token ids so far
    lengths: torch.Tensor
    run: torch.Tensor               # coordinates in a row at the end (the next token's indices)
    marks: list                     # per row, each room's start: (sequence length before it, the logits that chose it)
    kept_plan: list                 # per row, its best plan before it gave rooms back
    it: torch.Tensor                # iterations of each row, discarded tokens included
    finished: torch.Tensor
    harvested: torch.Tensor         # finished, and its plan collected
    max_len: int = tk.CONTEXT_LENGTH
    cap: int = 3 * tk.CONTEXT_LENGTH    # iterations a row may take, rolled-back tokens included

    def left(self) -> torch.Tensor:
        """(B,) tokens each row may still write."""
        return torch.minimum(self.max_len - self.lengths, self.iterations_left())

    def iterations_left(self) -> torch.Tensor:
        return self.cap - self.it

    def rooms_written(self, r: int) -> list[list[int]]:
        """The tokens of each room in row r's sequence (the one being written: so far)."""
        starts = [length for length, _ in self.marks[r]] + [len(self.seqs[r])]
        return [self.seqs[r][a:b] for a, b in zip(starts, starts[1:])]

    def rewind(self, r: int, rooms: int, logits: torch.Tensor, step) -> None:
        """Row r back to before its last `rooms` rooms (the one being written counts): its
        decoding state (`backtrack.rewind`), its sequence, length and next-token logits as they
        were when the first of them was chosen (its cache columns get written over)."""
        backtrack.rewind(self.state, self.memo, step, r, rooms)
        for _ in range(rooms):
            length, chose = self.marks[r].pop()
        self.seqs[r] = self.seqs[r][:length]
        self.lengths[r] = length
        logits[r] = chose
        self.run[r] = 0

    def keep_rows(self, keep: torch.Tensor) -> "Rows":
        """Rows `keep` alone, in their order."""
        kept = rows_kept(self, keep)
        kept.state = self.state.keep_rows(keep)
        self.memo.keep_rows(keep.tolist())
        return kept


class Once:
    """The queue of a decoding that writes every item once. Items come a window at a time, in
    order, and within a window those whose boundary has the most vertices first: they take the
    most iterations, and a decoding's last steps wait for its slowest rows, so the slow ones
    start early. The window bounds how long an item waits behind later ones (the records come
    out in order). `sizes`: each item's boundary vertices.

    >>> q = Once([4, 8, 6, 10, 4], window=3)
    >>> q.take(2), q.take(2), q.take(2), q.pending()
    ([1, 2], [0, 3], [4], 0)
    """

    def __init__(self, sizes: list[int], window: int):
        n = len(sizes)
        self.order = [i for a in range(0, n, window)
                      for i in sorted(range(a, min(a + window, n)), key=lambda i: -sizes[i])]
        self.nxt = 0

    def pending(self) -> int:
        return len(self.order) - self.nxt

    def take(self, k: int) -> list[int]:
        idx = self.order[self.nxt:self.nxt + k]
        self.nxt += len(idx)
        return idx

    def unwanted(self) -> set[int]:
        """Items in flight no longer needed since the last call: none, here."""
        return set()


class Decoder:
    """One constrained decoding of `prompts` (token ids ending with the door, or with kept rooms).
    `keys` (n,): each draw's key to its randomness (`sampling.draw_keys`). `queue` says which
    items rows start next (`take`, `pending`; default `Once`, each once) and which rows in
    flight it no longer needs (`unwanted`): its owner may change it while `run` yields, as best
    of N does (`best_of.Draws`)."""

    def __init__(self, model, prompts, boundaries, config: DecoderConfig, sampled: bool, max_len: int,
                 keys: torch.Tensor, kept=None, width: int | None = None, queue=None):
        self.model, self.prompts, self.boundaries, self.kept = model, prompts, boundaries, kept
        self.config, self.sampled, self.max_len = config, sampled, max_len
        self.dev = next(model.parameters()).device
        self.tables = Tables.build(config, self.dev)
        self.keys = keys.to(self.dev)
        self.cap = 3 * max_len                       # iterations a row may take, rolled-back tokens included
        self.width = width or len(prompts)
        self.queue = queue or Once([len(b or ()) for b in boundaries], 2 * self.width)
        self.stages = STAGES

    def begin(self, idx: list[int]):
        """The prompts `idx` through the model, and their fresh decoding state."""
        ids, mask, xy, vx, pos, run = left_padded([self.prompts[i] for i in idx], self.dev)
        state = DecodeState.start([self.boundaries[i] for i in idx], self.config, self.dev,
                                  [self.kept[i] for i in idx] if self.kept else None, self.tables,
                                  [tk.prompt_door(self.prompts[i]) for i in idx])
        out = self.model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos,
                         use_cache=True)
        lens = torch.tensor([len(self.prompts[i]) for i in idx], device=self.dev)
        return state, out, ids.shape[1] - lens, run, lens

    def run(self) -> Iterator[tuple[int, list[int], int, int]]:
        """Each draw as it finishes: (its index in `prompts`, token ids, rooms rolled back,
        rooms given back)."""
        first = self.queue.take(self.width)
        if not first:
            return
        W = len(first)
        state, out, start, run, lengths = self.begin(first)
        z = lambda: torch.zeros(W, dtype=torch.bool, device=self.dev)
        self.rows = Rows(state, Memo(), first, [list(self.prompts[i]) for i in first], lengths, run,
                         [[] for _ in range(W)], [None] * W, torch.zeros(W, dtype=torch.long, device=self.dev),
                         z(), z(), self.max_len, self.cap)
        self.cache = RowCache(out.cache, start, max(self.max_len, max(map(len, self.prompts))))
        logits = out.logits[:, -1].float()
        while True:
            tok = self.choose(logits)
            yield from self.advance(tok, logits)
            self.drop_unwanted()
            rows = self.rows
            if bool(rows.harvested.all()) and self.queue.pending() == 0:
                return
            rows.run = torch.where(tk.is_coord(tok), rows.run + 1, 0)
            tok = self.shrink(tok)
            rows = self.rows
            _, raw = step(self.model, tok, rows.run, self.cache.point(rows.lengths), rows.lengths - 1, self.cache)
            logits = raw.float()
            self.refill(logits)

    @property
    def state(self) -> DecodeState:
        return self.rows.state

    @property
    def memo(self) -> Memo:
        return self.rows.memo

    def left(self) -> torch.Tensor:
        return self.rows.left()

    def choose(self, logits: torch.Tensor) -> torch.Tensor:
        """The next token of every row: the stages in their order, each one's instructions
        applied before the next one runs."""
        view = View(self.rows, logits, self.left)
        for stage in self.stages:
            for ins in stage(view):
                self.apply(ins, view)
        self.step = view.step
        return view.tok

    def apply(self, ins, view: View) -> None:
        """One stage's instruction (`stages`): the only place that edits masks and tokens and
        rewinds rows."""
        if apply_to_state(ins, view):
            return
        if isinstance(ins, Draw):
            masked = view.logits.masked_fill(~view.step.ok, float("-inf"))
            tok = self.draw(masked, torch.arange(len(masked), device=self.dev), 0)
            view.tok = torch.where(self.rows.finished, torch.full_like(tok, tk.PAD), tok)
        elif isinstance(ins, Rewind):
            self.rewind(ins, view)
        else:
            raise TypeError(f"not a stage instruction: {ins!r}")

    def rewind(self, ins: Rewind, view: View) -> None:
        """Rows back by their rooms; the policy's note of it; then, with `after`, their masks as
        rows between rooms, and with "draw" their tokens drawn again (a second choice in the
        iteration)."""
        rows = self.rows
        for r in ins.keep:
            rows.kept_plan[r] = rows.seqs[r] + [tk.EOS]
        for r, d in ins.rooms.items():
            rows.rewind(r, d, view.logits, view.step)
        if ins.then is not None:
            ins.then.apply(self.state, self.memo)
        view.rewound += list(ins.rooms)
        if ins.after is None:
            return
        back = torch.tensor(list(ins.rooms), device=self.dev)
        ok = between_rooms(self.state, self.memo, back, self.left(), view.logits[back].argmax(-1))
        if ins.after == "mask":
            view.step.ok[back] = ok
            return
        masked = view.logits[back].masked_fill(~ok, float("-inf"))
        view.tok = view.tok.clone()
        view.tok[back] = self.draw(masked, back, 1)

    def draw(self, masked: torch.Tensor, rows: torch.Tensor, salt: int) -> torch.Tensor:
        """The tokens of `rows` from their masked logits; a sampled draw's number comes from
        the row's key and iteration (`salt` 1: a second choice in the same iteration)."""
        if not self.sampled:
            return masked.argmax(-1)
        slot = torch.tensor(self.rows.slot, device=self.dev)[rows]
        u = uniform(self.keys[slot], 2 * self.rows.it[rows] + salt)
        return choose(masked, True, self.config.temperature, self.config.top_p, u)

    def advance(self, tok: torch.Tensor, logits: torch.Tensor) -> Iterator[tuple[int, list[int], int, int]]:
        """State, sequences and bookkeeping after the chosen tokens; yields the rows that
        finished (the kept plan where it scores better than the plan as it ended), as `run` does."""
        rows, state = self.rows, self.state
        new_room = tk.is_room_type(tok)
        backtrack.advance_rows(state, self.memo, self.step, tok)
        for i, (t, finished) in enumerate(zip(tok.tolist(), rows.finished.tolist())):
            if not finished:
                rows.seqs[i].append(t)
        rows.lengths = rows.lengths + (~rows.finished).long()
        rows.finished = rows.finished | (tok == tk.EOS) | (rows.lengths >= self.max_len)
        for r in new_room.nonzero().squeeze(1).tolist():
            rows.marks[r].append((int(rows.lengths[r]) - 1, logits[r].clone()))
        rows.it += 1
        rows.finished |= rows.it >= self.cap
        done = (rows.finished & ~rows.harvested).nonzero().squeeze(1).tolist()
        rows.harvested |= rows.finished
        for r in done:
            better = rows.kept_plan[r] is not None and state.retry.best_kept[r] > backtrack.score(state, self.step, r)
            yield (rows.slot[r], rows.kept_plan[r] if better else rows.seqs[r], int(state.retry.rolled_back[r]),
                   int(state.retry.given_back[r]))

    def drop_unwanted(self) -> None:
        """Rows writing an item the queue no longer needs (best of N: a draw of a prompt another
        draw has settled) stop, unreported, and are free for the next items."""
        unwanted = self.queue.unwanted()
        rows = self.rows
        if not unwanted or bool(rows.harvested.all()):
            return
        drop = [r for r in (~rows.harvested).nonzero().squeeze(1).tolist() if rows.slot[r] in unwanted]
        if drop:
            drop = torch.tensor(drop, device=self.dev)
            rows.finished[drop] = rows.harvested[drop] = True

    def shrink(self, tok: torch.Tensor) -> torch.Tensor:
        """With nothing left to start, rows whose plans are in leave the batch once they are
        half of it, so that a step's work shrinks with the plans still being written (their
        tokens `tok` with them; returns those of the rows kept). Neither queue here has more
        to start once `pending` is 0; one that had would find the batch narrower."""
        live = ~self.rows.harvested
        n = int(live.sum())
        if self.queue.pending() or n == 0 or n > len(live) // 2:
            return tok
        keep = live.nonzero().squeeze(1)
        self.rows = self.rows.keep_rows(keep)
        self.cache.keep_rows(keep)
        return tok[keep]

    def refill(self, logits: torch.Tensor) -> None:
        """Finished rows take up the next items of the queue, a group at a time (one model call
        each)."""
        rows = self.rows
        free_rows = rows.harvested.nonzero().squeeze(1)
        pending = self.queue.pending()
        if pending == 0 or len(free_rows) < min(max(1, len(rows.slot) // 8), pending):
            return
        idx = self.queue.take(len(free_rows))
        take = free_rows[:len(idx)]
        fresh, out, start, run_new, lens = self.begin(idx)
        self.state.replace_rows(take, fresh)
        self.cache.refill(take, out.cache, start)
        for r, i in zip(take.tolist(), idx):
            rows.seqs[r], rows.slot[r], rows.marks[r], rows.kept_plan[r] = list(self.prompts[i]), i, [], None
            self.memo.forget(r)
        rows.lengths[take], rows.run[take], rows.it[take] = lens, run_new, 0
        rows.finished[take] = rows.harvested[take] = False
        logits[take] = out.logits[:, -1].float()


@dataclass(frozen=True)
class Prompts:
    """What a decoding starts from, a row each: the token ids (ending with the door, or with kept
    rooms) and, for constrained decoding, the boundary (grid vertices), the kept rooms (lock and
    complete; None: none kept) and the key to the row's randomness (`sampling.draw_keys`;
    default: seed 0 and the row's place)."""
    ids: list
    boundaries: list | None = None
    kept: list | None = None
    keys: torch.Tensor | None = None

    def row_keys(self) -> torch.Tensor:
        return self.keys if self.keys is not None else draw_keys(0, torch.arange(len(self.ids)))


def constrained_ids(model, prompts: Prompts, config: DecoderConfig, sampled: bool = False,
                    max_len: int = tk.CONTEXT_LENGTH, width: int | None = None,
                    stats: dict | None = None) -> list[list[int]]:
    """Constrained decoding of all `prompts`, at most `width` rows in flight; `stats`, if given,
    receives each row's `rolled_back` and `given_back` counts."""
    out: list = [None] * len(prompts.ids)
    rolled, given = [0] * len(out), [0] * len(out)
    for i, seq, rolled[i], given[i] in Decoder(model, prompts.ids, prompts.boundaries, config, sampled, max_len,
                                               prompts.row_keys(), prompts.kept, width).run():
        out[i] = seq
    if stats is not None:
        stats["rolled_back"], stats["given_back"] = rolled, given
    return out
