"""Decoding plans from a model: greedy (the paper's), sampling, constrained and best of N.

Prompts are the ground-truth boundary and front door (the paper's setting) or nothing (whole
plans from BOS). Greedy and sample decoding are the model alone. Constrained decoding
(`constrained`: greedy under the masks, `constrained-sample`: sampling under them) keeps every
plan valid and overlap-free by construction (`ergoshort.decoding`). Best of N draws N
constrained samples per prompt and keeps one by a stated rule (`decoding.best_of.select_best`).
"""
from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Iterator, Sequence

import torch
from tqdm.auto import tqdm

from ..core import tokens as tk
from ..core.plan import FloorPlan, Generated
from ..core.shards import sharded
from ..decoding import DecoderConfig
from ..decoding.best_of import SELECTIONS, Draws, meets, select_best  # noqa: F401  (select_best: public here too)
from ..decoding.cache import RowCache, left_padded, step
from ..decoding.loop import Decoder, Prompts, constrained_ids
from ..decoding.room_sizes import RoomSizes
from ..decoding.sampling import draw_keys, sample, uniform
from ..knowledge.programme import Programme
from .config import DECODINGS, GenerateConfig, Stopped, decoder_config, decoder_settings  # noqa: F401  (decoder_settings: public here too)

# the programme's redraws take their randomness from keys apart from the first draws'
REDRAW_SEED = 104_729


def _append(seqs, tok, lengths, finished, max_len):
    """Append each unfinished row's token; (new lengths, new finished)."""
    for i, t in enumerate(tok.tolist()):
        if not finished[i]:
            seqs[i].append(t)
    lengths = lengths + (~finished).long()
    return lengths, finished | (tok == tk.EOS) | (lengths >= max_len)


@torch.inference_mode()
def generate_ids(model, prompts: Prompts | list[list[int]], decoding: str = "greedy",
                 config: DecoderConfig | None = None, max_len: int = tk.CONTEXT_LENGTH, width: int | None = None,
                 stats: dict | None = None) -> list[list[int]]:
    """Continue each prompt (token ids, or `Prompts` with the boundaries, kept rooms and draw keys
    that constrained decoding needs) until EOS or max_len, under `config` (default: no rule beyond
    validity switched on; temperature and top_p for every sampled decoding, the rest for
    constrained ones). Constrained decodings with `width`: at most that many rows in flight, a
    finished row taken over by the next prompt (greedy and sample decoding run the prompts as one
    batch). `stats` (a dict), if given, receives per-row `rolled_back` and `given_back` counts of
    constrained decoding."""
    if decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {', '.join(DECODINGS)}, got {decoding!r}")
    cfg = config or DecoderConfig()
    prompts = prompts if isinstance(prompts, Prompts) else Prompts(prompts)
    if not decoding.startswith("constrained"):
        if cfg.programme or cfg.reserve or cfg.keep_always or cfg.required_first or cfg.backtrack:
            raise ValueError("a room programme, `reserve`, `keep_always`, `required_first` and `backtrack` are "
                             "enforced by the constrained decoder: use constrained decoding")
        return _plain_ids(model, prompts.ids, decoding == "sample", max_len, cfg, prompts.row_keys())
    kept = prompts.kept
    ends_ok = [len(p) >= tk.DOOR_TOKENS and (p[-tk.DOOR_TOKENS] == tk.DOOR or (kept and kept[i]))
               for i, p in enumerate(prompts.ids)]
    if prompts.boundaries is None or not all(ends_ok):
        raise ValueError("constrained decoding needs boundary + door prompts (ending with the door, "
                         "or with the kept rooms given in `kept`)")
    return constrained_ids(model, prompts, cfg, decoding == "constrained-sample", max_len, width, stats)


def _plain_ids(model, prompts, sampled: bool, max_len: int, cfg: DecoderConfig, keys: torch.Tensor) -> list[list[int]]:
    """Greedy or sample decoding: the model alone, one batch, on the row cache (each row writes
    one column a step; a finished row writes over its last, which no one reads)."""
    dev = next(model.parameters()).device
    ids, mask, xy, vx, pos, run = left_padded(prompts, dev)
    keys = keys.to(dev)
    out = model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
    logits = out.logits[:, -1]
    seqs = [list(p) for p in prompts]
    lengths = torch.tensor([len(p) for p in prompts], device=dev)
    cache = RowCache(out.cache, ids.shape[1] - lengths, max_len)
    finished = lengths >= max_len
    for it in range(max_len - int(lengths.min())):
        logits = logits.float()
        tok = sample(logits, cfg.temperature, cfg.top_p, uniform(keys, torch.full_like(keys, 2 * it))) \
            if sampled else logits.argmax(-1)
        tok = torch.where(finished, torch.full_like(tok, tk.PAD), tok)
        lengths, finished = _append(seqs, tok, lengths, finished, max_len)
        if bool(finished.all()):
            break
        run = torch.where(tk.is_coord(tok), run + 1, 0)
        _, logits = step(model, tok, run, cache.point(lengths), lengths - 1, cache)
    return seqs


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
        for i, r in enumerate(plan.rooms):
            if len(set(r.polygon)) < 4:
                return f"kept_room_invalid: kept room {i} has {len(set(r.polygon))} distinct vertices (a room has 4 or more)"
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


def iter_generate(model, prompts: Sequence[FloorPlan] | None = None, config: GenerateConfig | None = None, *,
                  n: int = 0, stats: dict | None = None, skip: set[str] | frozenset = frozenset(),
                  **settings) -> Iterator[list[Generated]]:
    """`generate` a batch at a time: yields records (in prompt order) as soon as a batch's worth
    is finished, so a caller can write them while the rest are decoded. Prompts whose id is in
    `skip` (already written, when resuming) are left out; a draw's randomness follows from the
    seed and its prompt's place among all prompts (`sampling.draw_keys`), so a resumed run
    writes what an uninterrupted one would have, whatever the batch size (but for a rare sampled
    token that the rounding of other batch mates' arithmetic tips the other way). With `keep_rooms`
    (lock and complete), each prompt's rooms are written into the prompt after the door and
    kept exactly; the model writes the rest (under constrained decoding, around them).

    Constrained decodings run all prompts through one decoder that keeps `batch_size` rows in
    flight, a finished row taking up the next draw (docs/decoding.md, "Rows kept busy"). With
    `workers` > 1, that many processes of one thread each decode the batches in turn
    (`ergoshort.core.shards`); the plans are the same, with the same rare exception.

    With a room programme (`programme=`, constrained decodings), a plan that ended short of it
    (the decoder found no place for a missing room) is drawn again `programme_draws` times with
    `constrained-sample` and the best draw that meets it is kept; a prompt whose draws all fall
    short gets the record `programme_unmet: <what is missing>`, never a plan that breaks the
    programme."""
    cfg = GenerateConfig.of(config, **settings)         # a bad setting fails here, not in a worker
    cfg = dataclasses.replace(cfg, decoding=_checked_decoding(prompts, cfg))
    cfg = dataclasses.replace(cfg, decoder=cfg.resolved())      # worked out once for the whole run
    work = [(p.id, p) for p in prompts] if prompts is not None else [(f"scratch-{i}", None) for i in range(n)]
    todo = [(pos, pid, p) for pos, (pid, p) in enumerate(work) if pid not in skip]
    counts: dict = {"rolled_back": [], "given_back": []}
    run = _Run(model, cfg, counts)
    desc = f"generating ({cfg.decoding}{f', best of {cfg.samples}' if cfg.samples > 1 else ''})"
    bar = tqdm(total=len(work), desc=desc, disable=not cfg.progress, unit="plan")
    bar.update(len(work) - len(todo))
    method = "constrained" if cfg.decoding.startswith("constrained") else "plain"
    batches = sharded(run, todo, cfg.workers, method) if cfg.workers > 1 else getattr(run, method)(todo)
    try:
        for batch in batches:
            bar.update(len(batch))
            yield batch
    finally:
        bar.close()
        if stats is not None:
            stats.update(counts)


class _Run:
    """The batches of one `iter_generate` call."""

    def __init__(self, model, cfg: GenerateConfig, counts: dict):
        self.model, self.cfg, self.counts, self.decoder = model, cfg, counts, cfg.resolved()
        self.per_batch, self.samples, self.keep_rooms = max(1, cfg.batch_size // cfg.samples), cfg.samples, cfg.keep_rooms
        self.programme = self.decoder.programme if self.decoder.programme else None

    @functools.cached_property
    def learned(self):
        """The plausible programme that records' flaws are checked against, read once a run."""
        from ..knowledge.plausible import PlausibleProgramme
        return PlausibleProgramme.load()

    def plain(self, todo) -> Iterator[list[Generated]]:
        """Greedy and sample decoding: the model alone, one batch of prompts at a time."""
        for b in range(0, len(todo), self.per_batch):
            chunk = todo[b:b + self.per_batch]
            records, items = _chunk_items([(pid, p) for _, pid, p in chunk], self.keep_rooms, 1)
            if items:
                keys = draw_keys(self.cfg.seed, torch.tensor([chunk[it[0]][0] for it in items]))
                seqs = generate_ids(self.model, Prompts([it[1] for it in items], keys=keys), self.cfg.decoding,
                                    self.decoder, self.cfg.max_len)
                for it, s in zip(items, seqs):
                    records[it[0]] = tk.try_decode(s, chunk[it[0]][1])
            yield [records[j] for j in range(len(chunk))]

    def constrained(self, todo) -> Iterator[list[Generated]]:
        """Every draw of every prompt through one decoder; the records of the first prompts not
        yet yielded, a batch's worth at a time, as soon as they are settled. Best of N makes a
        prompt's draws one after another and stops at one no later draw could beat
        (`best_of.Draws`): the plan kept is the one all N draws would give."""
        S = self.samples
        records, items = _chunk_items([(pid, p) for _, pid, p in todo], self.keep_rooms, S, self.programme,
                                      self.decoder.room_sizes())
        keys = draw_keys(self.cfg.seed, torch.tensor([todo[it[0]][0] * S + k % S for k, it in enumerate(items)],
                                                 dtype=torch.long))
        best_of = Draws(len(items) // S, S, self.cfg.select, self.programme) if S > 1 else None
        dec = Decoder(self.model, [it[1] for it in items], [it[2] for it in items], self.decoder,
                      self.cfg.decoding == "constrained-sample", self.cfg.max_len, keys,
                      [it[3] for it in items] if self.keep_rooms else None, self.per_batch * S, best_of)
        self.item_of = {it[0]: it for it in items}      # a prompt's first draw, for the programme's redraws
        emitted = 0
        for i, seq, rolled, given in _without_grad(dec.run() if items else iter(())):
            self.counts["rolled_back"].append(rolled)
            self.counts["given_back"].append(given)
            self._check_going()
            j = items[i][0]
            got = tk.try_decode(seq, todo[j][1])
            kept = best_of.add(i, got) if best_of else got
            if kept is not None:
                records[j] = kept
            while emitted < len(todo) and self._ready(records, emitted, len(todo)):
                yield self._batch(records, todo, emitted)
                emitted = min(emitted + self.per_batch, len(todo))
        while emitted < len(todo):
            yield self._batch(records, todo, emitted)
            emitted = min(emitted + self.per_batch, len(todo))

    def _check_going(self) -> None:
        """`Stopped` where the run's `keep_going` says so (asked with the draws made so far)."""
        done = len(self.counts["rolled_back"])
        if self.cfg.keep_going is not None and not self.cfg.keep_going(done):
            raise Stopped(f"after {done} draws")

    def _ready(self, records, at, n) -> bool:
        return all(j in records for j in range(at, min(at + self.per_batch, n)))

    def _batch(self, records, todo, at) -> list[Generated]:
        idx = range(at, min(at + self.per_batch, len(todo)))
        chunk = [(todo[j][1], todo[j][2]) for j in idx]
        got = {k: records[j] for k, j in enumerate(idx)}
        item_of = {k: self.item_of[j] for k, j in enumerate(idx) if j in self.item_of}
        self._check_going()
        if self.samples > 1 and self.decoder.plausible_fallback:
            _fall_back_to_constrained(self.model, got, item_of, chunk, self.cfg, self.learned)
        if self.programme:
            _meet_programme(self.model, got, item_of, chunk, self.cfg, [todo[j][0] for j in idx])
        return flag_flaws([got[k] for k in range(len(chunk))], self.programme, self.learned)


def flag_flaws(records: list[Generated], programme: Programme | None = None, learned=None) -> list[Generated]:
    """A constrained plan short of a guarantee says so beside the plan: its record carries the
    error `uncovered` (the share of the boundary in no room) where it does not tile its
    boundary, `implausible` (what the plausible programme's checks found) where it is not a
    plausible apartment, and `lacking` (`metrics.missing_required`) where it has no kitchen,
    bathroom or sleeping room (one the first check names already is not named twice); joined by
    "; ". The plausible programme (`learned`, default the shipped one) and the required rooms
    leave the types a user's `programme` names to it."""
    from ..evaluation.metrics import missing_required, plan_geometry
    from ..knowledge.plausible import PlausibleProgramme, problems
    named = (programme or Programme()).named()
    learned = (learned or PlausibleProgramme.load()).leaving(named)
    at = [k for k, r in enumerate(records) if r.plan is not None and r.error is None]
    out = list(records)
    for k, g in zip(at, plan_geometry([records[k].plan for k in at])):
        if not g.valid:
            continue
        flaws = [] if g.fully_covered else [f"uncovered: {max(100 * (1 - g.coverage), 0.05):.1f}% of the boundary is in no room"]
        found = [p for ps in problems(records[k].plan, learned).values() for p in ps]
        flaws += [f"implausible: {', '.join(found)}"] if found else []
        lacking = [m for m in missing_required(records[k].plan, named) if m not in found]
        flaws += [f"lacking: {', '.join(lacking)}"] if lacking else []
        if flaws:
            out[k] = dataclasses.replace(records[k], error="; ".join(flaws))
    return out


def _checked_decoding(prompts, cfg: GenerateConfig) -> str:
    """The decoding `iter_generate` runs (best of N: `constrained-sample`), or a ValueError."""
    decoding, batch_size, samples, select = cfg.decoding, cfg.batch_size, cfg.samples, cfg.select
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
    return decoding


def _without_grad(it: Iterator) -> Iterator:
    """The items of generator `it`, each worked out in inference mode (no autograd, and less
    of torch's bookkeeping on each of the decoder's many small operations; the caller's own code
    between them keeps its grad mode)."""
    while True:
        with torch.inference_mode():
            got = next(it, None)
        if got is None:
            return
        yield got


def programme_problem(plan: FloorPlan, programme: Programme | None, sizes: RoomSizes,
                      keep_rooms: bool = False) -> str | None:
    """`programme_unmet: why` where the outline (less its kept rooms) cannot hold the
    programme's rooms at all (`Programme.cannot_fit`), else None."""
    if not programme:
        return None
    free = plan.boundary_polygon().area - (sum(p.area for p in plan.room_polygons()) if keep_rooms else 0)
    tokens = tk.CONTEXT_LENGTH - len(tk.encode_ids(plan, rooms=keep_rooms, eos=False))
    kept = [0] * len(programme.minimum)
    for r in plan.rooms if keep_rooms else ():
        kept[r.type] += 1
    rest = Programme(tuple(max(0, lo - k) for lo, k in zip(programme.minimum, kept)), programme.maximum)
    why = rest.cannot_fit(free, tokens, sizes.min_area, tk.segment_length(4))
    return f"programme_unmet: {why} (found before decoding)" if why else None


def _chunk_items(chunk, keep_rooms: bool, samples: int, programme: Programme | None = None,
                 sizes: RoomSizes | None = None):
    """(error records of the prompts that cannot be decoded, by chunk index; per draw of the
    others: (chunk index, prompt ids, boundary, kept rooms))."""
    records: dict[int, Generated] = {}
    items = []
    sizes = sizes or (RoomSizes.load() if programme else None)       # read once a chunk
    for j, (pid, p) in enumerate(chunk):
        problem = prompt_problem(p, keep_rooms) if p is not None else None
        if problem is None and p is not None and programme:
            problem = programme_problem(p, programme, sizes, keep_rooms)
        if problem is not None:
            records[j] = Generated(pid, None, problem)
            continue
        ids = tk.encode_ids(p, rooms=keep_rooms, eos=False) if p is not None else [tk.BOS]
        kept = [(r.type, r.polygon) for r in p.rooms] if keep_rooms and p is not None else None
        items += [(j, ids, list(p.boundary) if p is not None else None, kept)] * samples
    return records, items


def _short(rec: Generated, programme: Programme) -> bool:
    return rec.plan is not None and not meets(rec.plan, programme)


def _fall_back_to_constrained(model, records, item_of, chunk, cfg: GenerateConfig, learned) -> None:
    """Best of N: the prompts none of whose draws is a plausible apartment are decoded once more
    under the constrained preset (greedy, with the give-back that the draws go without), and
    that plan joins the ranking (`select_best`), in which a plausible plan comes first. A user's
    programme and context length carry over; the draws' other settings do not. `learned`: the
    plausible programme, read once a run."""
    from ..knowledge.plausible import problems
    bad = [k for k, r in records.items() if k in item_of and r.plan is not None
           and any(problems(r.plan, learned).values())]
    if not bad:
        return
    items = [item_of[k] for k in bad]
    programme = cfg.resolved().programme
    prompts = Prompts([it[1] for it in items], [it[2] for it in items],
                      [it[3] for it in items] if items[0][3] is not None else None)
    seqs = generate_ids(model, prompts, "constrained", decoder_config("constrained", programme=programme),
                        cfg.max_len)
    for k, seq in zip(bad, seqs):
        records[k] = select_best([records[k], tk.try_decode(seq, chunk[k][0])], cfg.select, programme or None)


# A first draw short of the programme by more rooms than this is not drawn again: under real
# flats' own programmes, first draws that fall short lack one to four rooms, and redraws find them
REDRAW_MISSING = 4


def _meet_programme(model, records, item_of, chunk, cfg: GenerateConfig, places) -> None:
    """Redraw the prompts whose plan ended short of the programme; refuse those still short.
    `places`: each chunk prompt's place in the run (the redraws' keys follow from it)."""
    programme, draws, select = cfg.resolved().programme, cfg.programme_draws, cfg.select
    short = [j for j, r in records.items() if _short(r, programme)
             and programme.missing([room.type for room in r.plan.rooms]) <= REDRAW_MISSING]
    if short and draws > 0:
        items = [item_of[j] for j in short for _ in range(draws)]
        keys = draw_keys(cfg.seed + REDRAW_SEED, torch.tensor([places[j] * draws + k for j in short for k in range(draws)]))
        prompts = Prompts([it[1] for it in items], [it[2] for it in items],
                          [it[3] for it in items] if items[0][3] is not None else None, keys)
        seqs = generate_ids(model, prompts, "constrained-sample", cfg.resolved(), cfg.max_len)
        for n, j in enumerate(short):
            drawn = [tk.try_decode(sq, chunk[j][0]) for sq in seqs[n * draws:(n + 1) * draws]]
            best = select_best(drawn, select, programme)
            if best.plan is not None and not _short(best, programme):
                records[j] = best
    for j in [j for j, r in records.items() if _short(r, programme)]:
        types = [r.type for r in records[j].plan.rooms]
        how = (f"in {1 + draws} draws" if j in short else
               f"for {programme.missing(types)} of them; not drawn again, as redraws move rooms rather than "
               f"find space for more than {REDRAW_MISSING}")
        records[j] = Generated(chunk[j][0], None, f"programme_unmet: {programme.shortfall(types)} (the decoder "
                                                  f"found no place for the missing rooms {how})")


def generate(model, prompts: Sequence[FloorPlan] | None = None, config: GenerateConfig | None = None, *,
             n: int = 0, stats: dict | None = None, **settings) -> list[Generated]:
    """A `Generated` (the plan, or the error when a sequence does not parse or a prompt cannot be
    decoded, see `prompt_problem`) for each prompt plan (its boundary and door), or `n` whole
    plans from nothing. With `samples` > 1, each prompt is drawn `samples` times under
    `constrained-sample` (with best of N's settings, `decoder_settings`, where they are not given)
    and `select_best` keeps one.
    `stats`, if given, collects `rolled_back` and `given_back` (rooms rolled back and given back
    per drawn plan, constrained decodings)."""
    return [r for batch in iter_generate(model, prompts, config, n=n, stats=stats, **settings) for r in batch]


def kept_rooms(plan: FloorPlan, spec: str) -> FloorPlan:
    """The plan with only the rooms `spec` names: indices and/or type names, comma-separated
    ("0,2", "kitchen,bathroom", "living,3"); a type keeps every room of that type.

    >>> from ergoshort.core.plan import FrontDoor, Room, RoomType
    >>> sq = lambda x: ((x, 0), (x + 10, 0), (x + 10, 10), (x, 10))
    >>> p = FloorPlan(((0, 0), (40, 0), (40, 10), (0, 10)), FrontDoor((0, 0), (0, 5)),
    ...               tuple(Room(t, sq(10 * i)) for i, t in enumerate([RoomType.LIVING, RoomType.KITCHEN, RoomType.KITCHEN])))
    >>> [r.type.name for r in kept_rooms(p, "kitchen").rooms], len(kept_rooms(p, "0,2").rooms)
    (['KITCHEN', 'KITCHEN'], 2)
    """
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
    from ..core.plan import PlanError, iter_records, record_id
    path = Path(path)
    if not path.exists():
        return set()
    data = path.read_bytes()
    keep = data[: data.rfind(b"\n") + 1]
    if len(keep) != len(data):
        with open(path, "r+b") as f:
            f.truncate(len(keep))
    ids = set()
    for n, obj, err in iter_records(path):
        if err is not None or not isinstance(obj, dict):
            raise PlanError(f"{path}:{n}: not a generated record; cannot resume into this file")
        try:
            ids.add(record_id(obj, f"{path}:{n}"))
        except PlanError as e:
            raise PlanError(f"{e}; cannot resume into this file") from None
    return ids


def append_records(f, records: list[Generated]) -> None:
    """Append whole lines and push them to disk: the file is valid JSON Lines between batches."""
    import json
    import os
    f.write("".join(json.dumps(r.to_dict(), separators=(",", ":")) + "\n" for r in records))
    f.flush()
    os.fsync(f.fileno())


def write_generated(path: str | Path, records: list[Generated]) -> Path:
    from ..core.plan import write_jsonl
    return write_jsonl(path, records)
