"""Batched decoding with the KV cache: greedy (the paper's), sampling, constrained and best of N.

Prompts are the ground-truth boundary and front door (the paper's setting) or nothing (whole
plans from BOS). Greedy and sample decoding are the model alone. Constrained decoding
(`constrained`: greedy under the masks, `constrained-sample`: sampling under them) keeps every
plan valid and overlap-free by construction (`ergoshort.constraints`): a room that gets stuck is
rolled back to the end of the previous room (its row of the preallocated KV cache, `RowCache`,
writes the retry over it; nothing is copied or run again), and retried with its start point
forbidden. Best of N draws N
constrained samples per prompt and keeps one by a stated rule (`select_best`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterator, Sequence

import torch
from tqdm.auto import tqdm

from . import tokens as tk
from .constraints import PlanState, Programme, RoomSizes
from .plan import FloorPlan, Generated

DECODINGS = ("greedy", "sample", "constrained", "constrained-sample")
# Constrained decodings take the prompts of this many batches at a time and keep a batch's rows
# busy: a row whose plan is finished starts the next prompt (docs/decoding.md, "Keeping the batch busy")
REFILL_BATCHES = 4
SELECTIONS = ("coverage-then-ergonomic",)
# Best of N's draws, each setting unless told otherwise (docs/decoding.md, "Best of N"): at
# temperature 1.0 more than half the draws use up their retries (0.7: 76.5 / 74.5% of plans fully
# covered on 200 validation prompts); the required rooms first and kept space for (`required_first`,
# `reserve`), which cost a single draw coverage, and which the selection of the best draw pays
# for; no rooms given back (`backtrack`), which cost its draws coverage on validation prompts
BEST_OF = {"temperature": 0.7, "required_first": True, "reserve": True, "backtrack": 0}
# Every constrained decoding's settings unless told otherwise: a plan that would end lacking a
# required room may give up to 24 rooms back (docs/decoding.md, "Giving rooms back")
CONSTRAINED = {"backtrack": 24}


def decoder_settings(decoding: str, samples: int = 1) -> dict:
    """The settings a decoding draws with unless told otherwise: every constrained decoding's
    (`CONSTRAINED`), under best of N's own (`BEST_OF`)."""
    if samples > 1:
        return {**CONSTRAINED, **BEST_OF}
    return dict(CONSTRAINED) if decoding.startswith("constrained") else {}


def _sample(logits, temperature, top_p, gen):
    probs = torch.softmax(logits / max(temperature, 1e-6), -1)
    if top_p < 1.0:
        sp, si = probs.sort(-1, descending=True)
        keep = sp.cumsum(-1) - sp < top_p
        sp = torch.where(keep, sp, 0.0)
        probs = torch.zeros_like(probs).scatter(-1, si, sp)
    return torch.multinomial(probs, 1, generator=gen).squeeze(-1)


def _left_padded(prompts: list[list[int]], dev):
    """Prompts left-padded into one batch with their indices, mask and position ids."""
    B, P = len(prompts), max(map(len, prompts))
    ids = torch.full((B, P), tk.PAD, dtype=torch.long)
    mask = torch.zeros((B, P), dtype=torch.long)
    for i, p in enumerate(prompts):
        ids[i, P - len(p):] = torch.tensor(p)
        mask[i, P - len(p):] = 1
    xy, vx = tk.indices(ids)
    pos = (mask.cumsum(1) - 1).clamp_min(0)
    # coordinates in a row at the end of each prompt (the next token's indices follow from it)
    run = tk.coordinate_runs(ids)[:, -1]
    return ids.to(dev), mask.to(dev), xy.to(dev), vx.to(dev), pos.to(dev), run.to(dev)


def _append(seqs, tok, lengths, finished, max_len):
    """Append each unfinished row's token; (new lengths, new finished)."""
    for i, t in enumerate(tok.tolist()):
        if not finished[i]:
            seqs[i].append(t)
    lengths = lengths + (~finished).long()
    return lengths, finished | (tok == tk.EOS) | (lengths >= max_len)


class RowCache:
    """Keys and values of B sequences in preallocated columns, written at a column of each row's
    own (its sequence length, so a rolled-back row writes over the room it dropped): the cache
    never grows or gets copied, and attention spans only the columns in use. A stand-in for the
    library's cache with the one method GPT-2's attention calls (`update`)."""

    def __init__(self, prefill, start: torch.Tensor, width: int):
        layers = [(layer.keys, layer.values) for layer in prefill.layers]
        B, H, P, D = layers[0][0].shape
        self.keys = [k.new_zeros(B, H, width, D) for k, _ in layers]
        self.values = [v.new_zeros(B, H, width, D) for _, v in layers]
        for l, (k, v) in enumerate(layers):
            self.keys[l][:, :, :P], self.values[l][:, :, :P] = k, v
        self.start = start                          # first column of each row (left padding before it)
        self.ar = torch.arange(B, device=start.device)
        self.col = self.start.clone()
        self.used = P

    def refill(self, rows: torch.Tensor, prefill, start: torch.Tensor) -> None:
        """Rows that take up new prompts: their prompts' keys and values (a left-padded prefill
        of just those prompts) in the first columns, their own start column."""
        for l, layer in enumerate(prefill.layers):
            P = layer.keys.shape[2]
            self.keys[l][rows, :, :P] = layer.keys
            self.values[l][rows, :, :P] = layer.values
        self.start[rows] = start

    def point(self, length: torch.Tensor) -> torch.Tensor:
        """Before a step: each row's next token goes to column start + length - 1. Returns the
        4-D attention mask (B, 1, 1, columns in use) of the columns each row may see."""
        self.col = self.start + length - 1
        self.used = int(self.col.max()) + 1
        c = torch.arange(self.used, device=self.col.device)[None]
        return ((c >= self.start[:, None]) & (c <= self.col[:, None]))[:, None, None]

    def update(self, key_states, value_states, layer_idx, *args, **kw):
        k, v = self.keys[layer_idx], self.values[layer_idx]
        k[self.ar, :, self.col] = key_states[:, :, 0]
        v[self.ar, :, self.col] = value_states[:, :, 0]
        return k[:, :, :self.used], v[:, :, :self.used]


def _step(model, tok, run, mask, pos, cache):
    nxy, nvx = tk.next_indices(run)
    out = model(input_ids=tok[:, None], xy_ids=nxy[:, None], vertex_ids=nvx[:, None], attention_mask=mask,
                position_ids=pos[:, None].clamp_max(model.config.n_positions - 1), cache=cache, use_cache=True)
    return out.cache, out.logits[:, -1]


@torch.no_grad()
def generate_ids(model, prompts: list[list[int]], decoding: str = "greedy", max_len: int = tk.CONTEXT_LENGTH,
                 temperature: float = 1.0, top_p: float = 0.9, seed: int = 0,
                 boundaries: list | None = None, sizes: RoomSizes | None = None, max_retries: int = 8,
                 stats: dict | None = None, programme: Programme | str | None = None,
                 kept: list | None = None, width: int | None = None, reserve: bool = False,
                 avoid_slivers: bool = False, required_first: bool = False, backtrack: int = 0) -> list[list[int]]:
    """Continue each prompt (token ids) until EOS or max_len; one batch, left-padded.
    `stats` (a dict), if given, receives per-row `rolled_back` counts for constrained decoding.
    Constrained decodings with `width`: at most that many rows in flight, a finished row taken
    over by the next prompt (greedy and sample decoding always run the prompts as one batch).
    `reserve` (constrained decodings): a room may not close where it takes the last place for a
    required room (kitchen, bathroom, sleeping room) the plan still lacks (off by default: it
    costs coverage, docs/decoding.md). `avoid_slivers`: prefer edges that leave no gap narrower
    than the smallest room beside them (rule 2e; off by default, measured in docs/decoding.md).
    `required_first`: while a plan lacks a required room and one fits, a new room is of a
    lacking type (off by default: the ergonomic model loses its lead, docs/decoding.md).
    `backtrack`: rooms a plan that would end lacking a required room may give back, in all, to
    make a place for it (`PlanState.give_back`); it never ends worse than before it gave any."""
    if decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {', '.join(DECODINGS)}, got {decoding!r}")
    if isinstance(programme, str):
        programme = Programme.parse(programme)
    if (programme or reserve or required_first or backtrack) and not decoding.startswith("constrained"):
        raise ValueError("a room programme, `reserve`, `required_first` and `backtrack` are enforced by the "
                         "constrained decoder: use constrained decoding")
    if decoding.startswith("constrained"):
        ends_ok = [len(p) >= tk.DOOR_TOKENS and (p[-tk.DOOR_TOKENS] == tk.DOOR or (kept and kept[i]))
                   for i, p in enumerate(prompts)]
        if boundaries is None or not all(ends_ok):
            raise ValueError("constrained decoding needs boundary + door prompts (ending with the door, "
                             "or with the kept rooms given in `kept`)")
        return _constrained_ids(model, prompts, boundaries, decoding == "constrained-sample", max_len,
                                temperature, top_p, seed, sizes, max_retries, stats, programme, kept, width,
                                reserve, avoid_slivers, required_first, backtrack)
    dev = next(model.parameters()).device
    B = len(prompts)
    ids, mask, xy, vx, pos, run = _left_padded(prompts, dev)
    gen = torch.Generator(device=dev).manual_seed(seed)
    out = model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
    cache, logits = out.cache, out.logits[:, -1]
    last_pos = pos[:, -1]
    seqs = [list(p) for p in prompts]
    lengths = torch.tensor([len(p) for p in prompts], device=dev)
    finished = lengths >= max_len
    for step in range(max_len - int(lengths.min())):
        logits = logits.float()
        tok = logits.argmax(-1) if decoding == "greedy" else _sample(logits, temperature, top_p, gen)
        tok = torch.where(finished, torch.full_like(tok, tk.PAD), tok)
        lengths, finished = _append(seqs, tok, lengths, finished, max_len)
        if bool(finished.all()):
            break
        run = torch.where(tk.is_coord(tok), run + 1, 0)
        mask = torch.cat([mask, torch.ones(B, 1, dtype=mask.dtype, device=dev)], 1)
        last_pos = last_pos + 1
        # (a finished sequence keeps being fed PAD; its outputs are ignored)
        cache, logits = _step(model, tok, run, mask, last_pos, cache)
    return seqs


def _constrained_ids(model, prompts, boundaries, sample, max_len, temperature, top_p, seed, sizes,
                     max_retries, stats, programme=None, kept=None, width=None, reserve=False,
                     avoid_slivers=False, required_first=False, backtrack=0):
    """Constrained decoding of all `prompts` with at most `width` rows in flight: when rows
    finish, the next prompts take their places (their prompts run through the model, their
    decoding state starts afresh, their cache rows are written over), so that a batch does not
    wait, mostly empty, for its slowest plan."""
    dev = next(model.parameters()).device
    n_all = len(prompts)
    W = min(width or n_all, n_all)
    sizes = sizes or RoomSizes.load()
    gen = torch.Generator(device=dev).manual_seed(seed)

    def begin(idx):      # the prompts `idx` through the model, and their fresh decoding state
        ids, mask, xy, vx, pos, run = _left_padded([prompts[i] for i in idx], dev)
        st = PlanState([boundaries[i] for i in idx], dev, sizes, max_retries, programme=programme,
                       kept=[kept[i] for i in idx] if kept else None, reserve=reserve,
                       avoid_slivers=avoid_slivers, required_first=required_first, backtrack=backtrack)
        out = model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
        lens = torch.tensor([len(prompts[i]) for i in idx], device=dev)
        return st, out, ids.shape[1] - lens, run, lens

    slot = list(range(W))                             # the prompt each row is decoding
    state, out, start, run, lengths = begin(slot)
    nxt = W                                           # the next prompt to start
    seqs = [list(prompts[i]) for i in slot]
    results: list = [None] * n_all
    rolled = [0] * n_all
    given = [0] * n_all
    # per row, each room's start: (sequence length before it, the logits that chose it)
    marks: list[list] = [[] for _ in slot]
    kept_plan: list = [None] * W                      # per row, its best plan before it gave rooms back
    widest = max(len(p) for p in prompts) - min(len(p) for p in prompts)
    cache = RowCache(out.cache, start, widest + max_len)
    logits = out.logits[:, -1].float()
    finished = torch.zeros(W, dtype=torch.bool, device=dev)
    harvested = torch.zeros(W, dtype=torch.bool, device=dev)   # finished, its plan collected
    it = torch.zeros(W, dtype=torch.long, device=dev)          # iterations of each row, discarded tokens included
    cap = 3 * max_len
    batch_refill = max(1, W // 8)                     # start prompts in groups: one model call each
    while True:
        left = torch.minimum(max_len - lengths, cap - it)
        top = logits.argmax(-1)
        wants_end = (top == tk.EOS) | tk.is_room_type(top)
        ok, stuck = state.allowed(left, wants_end)
        if bool(stuck.any()):
            rows = stuck.nonzero().squeeze(1)
            in_room = rows[state.in_room[rows]]
            retry = torch.ones(len(rows), dtype=torch.bool, device=dev)
            if in_room.numel():
                retry_in = state.rollback(in_room)
                for r, keep in zip(in_room.tolist(), retry_in.tolist()):
                    _rewind(r, 1, seqs, lengths, logits, run, marks)   # its columns get written over
                    retry[(rows == r).nonzero().squeeze(1)] = keep
                left = torch.minimum(max_len - lengths, cap - it)
                # the rolled-back rows now stand between rooms; every other row's mask stands
                ok[in_room] = state.between_rooms(in_room, left)
                stuck_again = stuck.clone()
                stuck_again[in_room] = ~ok[in_room].any(1)
            else:
                stuck_again = stuck
            give_up = rows[~retry | stuck_again[rows]]
            ok[give_up] = False
            ok[give_up, tk.EOS] = True                       # out of retries: the plan ends here
        masked = logits.masked_fill(~ok, float("-inf"))
        tok = _sample(masked, temperature, top_p, gen) if sample else masked.argmax(-1)
        tok = torch.where(finished, torch.full_like(tok, tk.PAD), tok)
        if backtrack:
            tok = _give_back(state, tok, logits, lengths, run, seqs, marks, kept_plan, max_len, cap - it,
                             sample, temperature, top_p, gen)
        new_room = tk.is_room_type(tok)
        state.update(tok)
        lengths, finished = _append(seqs, tok, lengths, finished, max_len)
        for r in new_room.nonzero().squeeze(1).tolist():
            marks[r].append((int(lengths[r]) - 1, logits[r].clone()))
        it += 1
        finished |= it >= cap
        for r in (finished & ~harvested).nonzero().squeeze(1).tolist():
            better = kept_plan[r] is not None and state.best_kept[r] > state.score(r)
            results[slot[r]], rolled[slot[r]] = kept_plan[r] if better else seqs[r], int(state.rolled_back[r])
            given[slot[r]] = int(state.given_back[r])
        harvested |= finished
        if bool(harvested.all()) and nxt == n_all:
            break
        run = torch.where(tk.is_coord(tok), run + 1, 0)
        _, raw = _step(model, tok, run, cache.point(lengths), lengths - 1, cache)
        logits = raw.float()
        free_rows = harvested.nonzero().squeeze(1)
        if nxt < n_all and (len(free_rows) >= min(batch_refill, n_all - nxt)):
            rows = free_rows[:n_all - nxt]
            idx = list(range(nxt, nxt + len(rows)))
            nxt += len(rows)
            fresh, out, start, run_new, lens = begin(idx)
            state.replace_rows(rows, fresh)
            cache.refill(rows, out.cache, start)
            for r, i in zip(rows.tolist(), idx):
                seqs[r], slot[r], marks[r], kept_plan[r] = list(prompts[i]), i, [], None
            lengths[rows], run[rows], it[rows] = lens, run_new, 0
            finished[rows] = harvested[rows] = False
            logits[rows] = out.logits[:, -1].float()
    if stats is not None:
        stats["rolled_back"] = rolled
        stats["given_back"] = given
    return results


def _rewind(r, rooms, seqs, lengths, logits, run, marks) -> None:
    """Row r back to before its last `rooms` rooms (the one being written counts): its sequence,
    length and next-token logits as they were when the first of them was chosen."""
    for _ in range(rooms):
        length, chose = marks[r].pop()
    seqs[r] = seqs[r][:length]
    lengths[r] = length
    logits[r] = chose
    run[r] = 0


def _give_back(state, tok, logits, lengths, run, seqs, marks, kept_plan, max_len, iters_left, sample, temperature,
               top_p, gen):
    """Rows whose plan would end (EOS) lacking a required room give their last rooms back
    (`PlanState.give_back`): their sequences, lengths and logits go back to before the first room
    dropped, and they choose again (a lacking room, which now fits); a plan as it would have ended
    is kept in `kept_plan` where it is the row's best so far. Returns the tokens."""
    ending = (tok == tk.EOS).nonzero().squeeze(1)
    if ending.numel() == 0:
        return tok
    depth, best = state.give_back(ending)
    for r in ending[best].tolist():
        kept_plan[r] = seqs[r] + [tk.EOS]
    back = ending[depth > 0]
    if back.numel() == 0:
        return tok
    for r, d in zip(back.tolist(), depth[depth > 0].tolist()):
        _rewind(r, d, seqs, lengths, logits, run, marks)
    ok = state.between_rooms(back, torch.minimum(max_len - lengths, iters_left))
    masked = logits[back].masked_fill(~ok, float("-inf"))
    tok = tok.clone()
    tok[back] = _sample(masked, temperature, top_p, gen) if sample else masked.argmax(-1)
    return tok


def select_best(records: Sequence[Generated], rule: str = "coverage-then-ergonomic",
                programme: Programme | None = None) -> Generated:
    """One plan from several drawn for the same prompt: among the valid ones (with a programme,
    the valid ones that meet it, if any do), the largest covered share of the boundary, ties
    (within 1e-9) broken by the lower ergonomic cost (a plan with no cost counts as costlier than
    any with one), then by draw order. With no valid plan, the first parsed one, else the first
    record."""
    if rule not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {rule!r}")
    import math

    from .ergonomics import ergonomic_costs
    from .metrics import plan_geometry
    parsed = [(i, r.plan) for i, r in enumerate(records) if r.plan is not None]
    if not parsed:
        return records[0]
    geo = plan_geometry([p for _, p in parsed])
    valid = [(i, p, g) for (i, p), g in zip(parsed, geo) if g.valid]
    if not valid:
        return records[parsed[0][0]]
    if programme:
        valid = [v for v in valid if _meets(v[1], programme)] or valid
    costs = ergonomic_costs([p for _, p, _ in valid])
    key = lambda k: (-round(valid[k][2].coverage, 9), math.inf if math.isnan(costs[k].total) else costs[k].total, k)
    best = min(range(len(valid)), key=key)
    return records[valid[best][0]]


def prompt_problem(plan: FloorPlan, keep_rooms: bool = False) -> str | None:
    """Why a prompt (boundary + door, and with `keep_rooms` its rooms) cannot be decoded, as
    `code: reason`, or None. Checked before decoding, so one bad prompt becomes one error record
    instead of a failed run."""
    ids = tk.encode_ids(plan, rooms=keep_rooms, eos=False)
    room = tk.segment_length(4)          # the smallest room: a rectangle
    if len(ids) + room + 1 > tk.CONTEXT_LENGTH:
        return (f"prompt_too_long: the boundary and door take {len(ids)} of the {tk.CONTEXT_LENGTH}-token "
                f"context, leaving no room for a room ({room} tokens) and EOS")
    boundary = plan.boundary_polygon()
    if not boundary.is_valid or boundary.area == 0:
        return "boundary_not_simple: the boundary crosses or touches itself, or encloses no area"
    door = plan.door_segment()
    if door.length == 0:
        return "door_empty: the front door's two points are the same"
    if not boundary.exterior.buffer(1e-6).covers(door):
        return f"door_not_on_boundary: the front door {list(plan.door.points)} does not lie on the boundary"
    if keep_rooms:
        polys = plan.room_polygons()
        for i, p in enumerate(polys):
            if not p.is_valid or p.area == 0:
                return f"kept_room_invalid: kept room {i} crosses or touches itself, or encloses no area"
            if not boundary.buffer(1e-6).covers(p):
                return f"kept_room_outside: kept room {i} ({plan.rooms[i].type.label}) leaves the boundary"
            for j in range(i):
                if p.intersection(polys[j]).area > 0:
                    return f"kept_rooms_overlap: kept rooms {j} and {i} overlap"
    return None


def iter_generate(model, prompts: Sequence[FloorPlan] | None = None, n: int = 0, decoding: str = "greedy",
                  batch_size: int = 64, progress: bool = True, samples: int = 1,
                  select: str = "coverage-then-ergonomic", seed: int = 0, stats: dict | None = None,
                  skip: set[str] | frozenset = frozenset(), keep_rooms: bool = False,
                  programme_draws: int = 8, **kw) -> Iterator[list[Generated]]:
    """`generate` one batch at a time: yields each batch's records (in prompt order) as soon as
    it is finished, so a caller can write them before the next batch starts. Prompts whose id is
    in `skip` (already written, when resuming) are left out; batches keep the positions, and so
    the seeds, they have in an uninterrupted run. With `keep_rooms` (lock and complete), each
    prompt's rooms are written into the prompt after the door and kept exactly; the model
    writes the rest (under constrained decoding, around them).

    With a room programme (`programme=`, constrained decodings), a plan that ended short of it
    (the decoder found no place for a missing room) is drawn again `programme_draws` times with
    `constrained-sample` and the best draw that meets it is kept; a prompt whose draws all fall
    short gets the record `programme_unmet: <what is missing>`, never a plan that breaks the
    programme."""
    if decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {', '.join(DECODINGS)}, got {decoding!r}")
    if batch_size < 1 or samples < 1:
        raise ValueError(f"batch size and samples must be at least 1, got {batch_size} and {samples}")
    if samples > 1:
        if prompts is None:
            raise ValueError("best of N needs prompts (boundary + door)")
        if select not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {select!r}")
        decoding = "constrained-sample"
    if decoding.startswith("constrained") and prompts is None:
        raise ValueError("constrained decoding needs prompts (boundary + door)")
    programme = kw.get("programme")
    if isinstance(programme, str):
        programme = kw["programme"] = Programme.parse(programme)
    if prompts is not None:
        work = [(p.id, p) for p in prompts]
    else:
        work = [(f"scratch-{i}", None) for i in range(n)]
    per_batch = max(1, batch_size // samples)      # whole prompts in a batch
    # constrained decodings keep batch_size rows in flight over REFILL_BATCHES batches' prompts
    per_chunk = per_batch * (REFILL_BATCHES if decoding.startswith("constrained") else 1)
    for k, v in decoder_settings(decoding, samples).items():
        kw.setdefault(k, v)
    rolled: list[int] = []
    given: list[int] = []
    desc = f"generating ({decoding}{f', best of {samples}' if samples > 1 else ''})"
    bar = tqdm(total=len(work), desc=desc, disable=not progress, unit="plan")
    bar.update(sum(pid in skip for pid, _ in work))
    try:
        for b in range(0, len(work), per_chunk):
            chunk = [(pid, p) for pid, p in work[b:b + per_chunk] if pid not in skip]
            if not chunk:
                continue
            records: dict[int, Generated] = {}
            items = []                              # (chunk index, prompt ids, boundary, kept rooms) per sample
            for j, (pid, p) in enumerate(chunk):
                problem = prompt_problem(p, keep_rooms) if p is not None else None
                if problem is not None:
                    records[j] = Generated(pid, None, problem)
                    continue
                ids = tk.encode_ids(p, rooms=keep_rooms, eos=False) if p is not None else [tk.BOS]
                kept = [(r.type, r.polygon) for r in p.rooms] if keep_rooms and p is not None else None
                items += [(j, ids, list(p.boundary) if p is not None else None, kept)] * samples
            if items:
                batch_stats: dict = {}
                extra = {"kept": [it[3] for it in items]} if keep_rooms else {}
                seqs = generate_ids(model, [it[1] for it in items], decoding,
                                    boundaries=[it[2] for it in items] if prompts is not None else None,
                                    seed=seed + b * samples, stats=batch_stats, width=per_batch * samples,
                                    **extra, **kw)
                rolled += batch_stats.get("rolled_back", [])
                given += batch_stats.get("given_back", [])
                drawn = [tk.try_decode(s, chunk[it[0]][0]) for it, s in zip(items, seqs)]
                for k in range(0, len(drawn), samples):
                    j = items[k][0]
                    records[j] = select_best(drawn[k:k + samples], select, programme) if samples > 1 else drawn[k]
                if programme:
                    _meet_programme(model, records, {it[0]: it for it in items}, chunk, programme, programme_draws,
                                    select, seed + 104_729 + b, kw)
            bar.update(len(chunk))
            yield [records[j] for j in range(len(chunk))]
    finally:
        bar.close()
        if stats is not None:
            stats["rolled_back"] = rolled
            stats["given_back"] = given


def _meets(plan: FloorPlan, programme: Programme) -> bool:
    return programme.satisfied_by([r.type for r in plan.rooms])


def _short(rec: Generated, programme: Programme) -> bool:
    return rec.plan is not None and not _meets(rec.plan, programme)


def _meet_programme(model, records, item_of, chunk, programme, draws, select, seed, kw) -> None:
    """Redraw the prompts whose plan ended short of the programme; refuse those still short."""
    short = [j for j, r in records.items() if _short(r, programme)]
    if short and draws > 0:
        items = [item_of[j] for j in short for _ in range(draws)]
        extra = {"kept": [it[3] for it in items]} if items[0][3] is not None else {}
        seqs = generate_ids(model, [it[1] for it in items], "constrained-sample",
                            boundaries=[it[2] for it in items], seed=seed, **extra, **kw)
        for n, j in enumerate(short):
            drawn = [tk.try_decode(sq, chunk[j][0]) for sq in seqs[n * draws:(n + 1) * draws]]
            best = select_best(drawn, select, programme)
            if best.plan is not None and not _short(best, programme):
                records[j] = best
    for j in [j for j, r in records.items() if _short(r, programme)]:
        lacks = programme.shortfall([r.type for r in records[j].plan.rooms])
        records[j] = Generated(chunk[j][0], None, f"programme_unmet: {lacks} (the decoder found no place for "
                                                  f"the missing rooms in {1 + draws} draws)")


def generate(model, prompts: Sequence[FloorPlan] | None = None, n: int = 0, decoding: str = "greedy",
             batch_size: int = 64, progress: bool = True, samples: int = 1,
             select: str = "coverage-then-ergonomic", seed: int = 0, stats: dict | None = None,
             **kw) -> list[Generated]:
    """A `Generated` (the plan, or the error when a sequence does not parse or a prompt cannot be
    decoded, see `prompt_problem`) for each prompt plan (its boundary and door), or `n` whole
    plans from nothing. With `samples` > 1, each prompt is drawn `samples` times under
    `constrained-sample` (with best of N's settings, `decoder_settings`, where they are not given)
    and `select_best` keeps one.
    `stats`, if given, collects `rolled_back` and `given_back` (rooms rolled back and given back
    per drawn plan, constrained decodings)."""
    return [r for batch in iter_generate(model, prompts, n, decoding, batch_size, progress, samples, select, seed,
                                         stats, **kw) for r in batch]


def kept_rooms(plan: FloorPlan, spec: str) -> FloorPlan:
    """The plan with only the rooms `spec` names: indices and/or type names, comma-separated
    ("0,2", "kitchen,bathroom", "living,3"); a type keeps every room of that type.

    >>> from ergoshort.plan import FrontDoor, Room, RoomType
    >>> sq = lambda x: ((x, 0), (x + 10, 0), (x + 10, 10), (x, 10))
    >>> p = FloorPlan(((0, 0), (40, 0), (40, 10), (0, 10)), FrontDoor((0, 0), (0, 5)),
    ...               tuple(Room(t, sq(10 * i)) for i, t in enumerate([RoomType.LIVING, RoomType.KITCHEN, RoomType.KITCHEN])))
    >>> [r.type.name for r in kept_rooms(p, "kitchen").rooms], len(kept_rooms(p, "0,2").rooms)
    (['KITCHEN', 'KITCHEN'], 2)
    """
    from .constraints import Programme
    keep: set[int] = set()
    for part in (s.strip().lower() for s in spec.split(",")):
        if not part:
            continue
        if part.isdigit():
            if int(part) >= len(plan.rooms):
                raise ValueError(f"--keep {part}: plan {plan.id!r} has {len(plan.rooms)} rooms (0..{len(plan.rooms) - 1})")
            keep.add(int(part))
        elif part.replace(" ", "_") in Programme.NAMES:
            t = Programme.NAMES[part.replace(" ", "_")]
            keep |= {i for i, r in enumerate(plan.rooms) if r.type == t}
        else:
            raise ValueError(f"--keep {part!r}: neither a room index nor a room type "
                             f"({', '.join(Programme.NAMES)})")
    return plan.replace(rooms=tuple(plan.rooms[i].canonical() for i in sorted(keep)))


def written_ids(path: str | Path) -> set[str]:
    """Ids already in a generated file (for --resume). A last line cut short by a kill is
    removed from the file first, so that appending continues valid JSON Lines."""
    import json
    path = Path(path)
    if not path.exists():
        return set()
    data = path.read_bytes()
    keep = data[: data.rfind(b"\n") + 1]
    if len(keep) != len(data):
        with open(path, "r+b") as f:
            f.truncate(len(keep))
    ids = set()
    for n, line in enumerate(keep.decode("utf-8").splitlines(), 1):
        if line.strip():
            try:
                ids.add(str(json.loads(line)["id"]))
            except (ValueError, KeyError, TypeError):
                raise ValueError(f"{path}:{n}: not a generated record; cannot resume into this file") from None
    return ids


def append_records(f, records: list[Generated]) -> None:
    """Append whole lines and push them to disk: the file is valid JSON Lines between batches."""
    import json
    import os
    f.write("".join(json.dumps(r.to_dict(), separators=(",", ":")) + "\n" for r in records))
    f.flush()
    os.fsync(f.fileno())


def write_generated(path: str | Path, records: list[Generated]) -> Path:
    from .plan import write_jsonl
    return write_jsonl(path, records)
