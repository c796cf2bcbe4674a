"""Decoding plans from a model: greedy (the paper's), sampling, constrained and best of N.

Prompts are the ground-truth boundary and front door (the paper's setting) or nothing (whole
plans from BOS). Greedy and sample decoding are the model alone. Constrained decoding
(`constrained`: greedy under the masks, `constrained-sample`: sampling under them) keeps every
plan valid and overlap-free by construction (`ergoshort.decoding`). Best of N draws N
constrained samples per prompt and keeps one by a stated rule (`decoding.best_of.select_best`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterator, Sequence

import torch
from tqdm.auto import tqdm

from . import tokens as tk
from .decoding import BEST_OF, CONSTRAINED, DecoderConfig
from .decoding.best_of import SELECTIONS, meets, select_best  # noqa: F401  (select_best: public here too)
from .decoding.cache import RowCache, left_padded, step
from .decoding.loop import constrained_ids
from .decoding.sampling import sample
from .plan import FloorPlan, Generated
from .programme import Programme
from .room_sizes import RoomSizes

DECODINGS = ("greedy", "sample", "constrained", "constrained-sample")
# Constrained decodings take the prompts of this many batches at a time and keep a batch's rows
# busy: a row whose plan is finished starts the next prompt (docs/decoding.md, "Keeping the batch busy")
REFILL_BATCHES = 4


def decoder_config(decoding: str, samples: int = 1, **settings) -> DecoderConfig:
    """The configuration a decoding draws with: best of N's preset, every other constrained
    decoding's, with `settings` over it."""
    preset = BEST_OF if samples > 1 else CONSTRAINED if decoding.startswith("constrained") else DecoderConfig()
    return preset.replace(**settings)


def decoder_settings(decoding: str, samples: int = 1) -> dict:
    """The settings a decoding draws with unless told otherwise (its preset's)."""
    return decoder_config(decoding, samples).settings()


def _append(seqs, tok, lengths, finished, max_len):
    """Append each unfinished row's token; (new lengths, new finished)."""
    for i, t in enumerate(tok.tolist()):
        if not finished[i]:
            seqs[i].append(t)
    lengths = lengths + (~finished).long()
    return lengths, finished | (tok == tk.EOS) | (lengths >= max_len)


@torch.no_grad()
def generate_ids(model, prompts: list[list[int]], decoding: str = "greedy", max_len: int = tk.CONTEXT_LENGTH,
                 seed: int = 0, boundaries: list | None = None, stats: dict | None = None,
                 kept: list | None = None, width: int | None = None, config: DecoderConfig | None = None,
                 **settings) -> list[list[int]]:
    """Continue each prompt (token ids) until EOS or max_len. `settings`: `DecoderConfig` fields
    (temperature and top_p for every sampled decoding; the rest for constrained decodings), over
    `config` (default: no rule beyond validity switched on). Constrained decodings with `width`:
    at most that many rows in flight, a finished row taken over by the next prompt (greedy and
    sample decoding run the prompts as one batch). `stats` (a dict), if given, receives per-row
    `rolled_back` and `given_back` counts of constrained decoding."""
    if decoding not in DECODINGS:
        raise ValueError(f"decoding must be one of {', '.join(DECODINGS)}, got {decoding!r}")
    cfg = (config or DecoderConfig()).replace(**settings)
    if not decoding.startswith("constrained"):
        if cfg.programme or cfg.reserve or cfg.required_first or cfg.backtrack:
            raise ValueError("a room programme, `reserve`, `required_first` and `backtrack` are enforced by the "
                             "constrained decoder: use constrained decoding")
        return _plain_ids(model, prompts, decoding == "sample", max_len, cfg, seed)
    ends_ok = [len(p) >= tk.DOOR_TOKENS and (p[-tk.DOOR_TOKENS] == tk.DOOR or (kept and kept[i]))
               for i, p in enumerate(prompts)]
    if boundaries is None or not all(ends_ok):
        raise ValueError("constrained decoding needs boundary + door prompts (ending with the door, "
                         "or with the kept rooms given in `kept`)")
    return constrained_ids(model, prompts, boundaries, cfg, decoding == "constrained-sample", max_len, seed,
                           kept, width, stats)


def _plain_ids(model, prompts, sampled: bool, max_len: int, cfg: DecoderConfig, seed: int) -> list[list[int]]:
    """Greedy or sample decoding: the model alone, one batch, on the row cache (each row writes
    one column a step; a finished row writes over its last, which no one reads)."""
    dev = next(model.parameters()).device
    ids, mask, xy, vx, pos, run = left_padded(prompts, dev)
    gen = torch.Generator(device=dev).manual_seed(seed)
    out = model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
    logits = out.logits[:, -1]
    seqs = [list(p) for p in prompts]
    lengths = torch.tensor([len(p) for p in prompts], device=dev)
    cache = RowCache(out.cache, ids.shape[1] - lengths, ids.shape[1] + max_len - int(lengths.min()))
    finished = lengths >= max_len
    for _ in range(max_len - int(lengths.min())):
        logits = logits.float()
        tok = sample(logits, cfg.temperature, cfg.top_p, gen) if sampled else logits.argmax(-1)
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
    decoding = _checked_decoding(prompts, decoding, batch_size, samples, select)
    programme = kw.get("programme")
    if isinstance(programme, str):
        programme = kw["programme"] = Programme.parse(programme)
    work = [(p.id, p) for p in prompts] if prompts is not None else [(f"scratch-{i}", None) for i in range(n)]
    per_batch = max(1, batch_size // samples)      # whole prompts in a batch
    # constrained decodings keep batch_size rows in flight over REFILL_BATCHES batches' prompts
    per_chunk = per_batch * (REFILL_BATCHES if decoding.startswith("constrained") else 1)
    for k, v in decoder_settings(decoding, samples).items():
        kw.setdefault(k, v)
    counts: dict = {"rolled_back": [], "given_back": []}
    desc = f"generating ({decoding}{f', best of {samples}' if samples > 1 else ''})"
    bar = tqdm(total=len(work), desc=desc, disable=not progress, unit="plan")
    bar.update(sum(pid in skip for pid, _ in work))
    try:
        for b in range(0, len(work), per_chunk):
            chunk = [(pid, p) for pid, p in work[b:b + per_chunk] if pid not in skip]
            if not chunk:
                continue
            records, items = _chunk_items(chunk, keep_rooms, samples)
            if items:
                batch_stats: dict = {}
                extra = {"kept": [it[3] for it in items]} if keep_rooms else {}
                seqs = generate_ids(model, [it[1] for it in items], decoding,
                                    boundaries=[it[2] for it in items] if prompts is not None else None,
                                    seed=seed + b * samples, stats=batch_stats, width=per_batch * samples,
                                    **extra, **kw)
                for key, got in counts.items():
                    got += batch_stats.get(key, [])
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
            stats.update(counts)


def _checked_decoding(prompts, decoding: str, batch_size: int, samples: int, select: str) -> str:
    """The decoding `iter_generate` runs (best of N: `constrained-sample`), or a ValueError."""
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


def _chunk_items(chunk, keep_rooms: bool, samples: int):
    """(error records of the prompts that cannot be decoded, by chunk index; per draw of the
    others: (chunk index, prompt ids, boundary, kept rooms))."""
    records: dict[int, Generated] = {}
    items = []
    for j, (pid, p) in enumerate(chunk):
        problem = prompt_problem(p, keep_rooms) if p is not None else None
        if problem is not None:
            records[j] = Generated(pid, None, problem)
            continue
        ids = tk.encode_ids(p, rooms=keep_rooms, eos=False) if p is not None else [tk.BOS]
        kept = [(r.type, r.polygon) for r in p.rooms] if keep_rooms and p is not None else None
        items += [(j, ids, list(p.boundary) if p is not None else None, kept)] * samples
    return records, items


def _short(rec: Generated, programme: Programme) -> bool:
    return rec.plan is not None and not meets(rec.plan, programme)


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
    from .plan import PlanError, iter_records, record_id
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
    from .plan import write_jsonl
    return write_jsonl(path, records)
