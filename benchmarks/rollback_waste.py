"""Where constrained decoding's iterations go, on the first N real prompts of a split:
python benchmarks/rollback_waste.py [--split valid] [--n 128] [--models ce,ergo]
Prints one JSON line per model: the rows' iterations (rolled-back tokens included) beside the
tokens of the sequences kept (prompts included); the tokens each policy discarded (a stuck room
rolled back, a room grown into its leftovers, rooms given back); why stuck rooms were stuck (the
model ends the room where it cannot close, nothing allowed, the most vertices); and, of the first
kind, why the room could not close (the closing rule's first test it fails) and the types of the
rooms ended under their minimum area; and each plan's iterations (median, 90th percentile,
most, and their rank correlation with the boundary's vertices, the order the queue starts
prompts in: `decoding.loop.Once`). A constrained run's
time follows its iterations, so this says what a rule that makes fewer rooms stick could save."""
import argparse
import collections
import json

import numpy as np
import torch

from ergoshort.decoding import loop, stages
from ergoshort.decoding.grid import any_cell, holds_squares
from ergoshort.decoding.rules import closing
from ergoshort.generation.generate import generate
from ergoshort.training.model import load_model
from ergoshort.core.paths import read_split
from ergoshort.core.plan import RoomType


def close_failure(state, r: int) -> str:
    """The first test of `closing.close_check` that row r's room fails where it stands."""
    rows = torch.tensor([r])
    window = closing.room_window(state, rows)
    interior = closing.closing_interior(state, rows, window)
    t = state.path.room_type[rows]
    area = int(interior.sum())
    if not bool(closing.closing_edge_ok(state, rows)[0]):
        return "closing edge"
    if bool(any_cell(interior & ~state.free[rows][:, window[0], window[1]], (1, 2))[0]):
        return "interior not free"
    if area < int(state.tables.min_area[t]):
        return "area under the type's minimum"
    if area > int(state.tables.max_area[t]):
        return "area over the type's largest"
    if not bool(holds_squares(interior, state.tables.min_width[t])[0]):
        return "no square of the type's width"
    return "outline or rooms still needed"


def measure(model, prompts) -> dict:
    counts = {k: collections.Counter() for k in ("discarded", "stuck", "cannot_close", "too_small")}
    per_plan = {}                       # prompt index: the plan's iterations
    iterations = kept = 0
    cause = {"now": None}

    causes = {"RolledBack": "stuck room rolled back", "Regrown": "room grown into its leftovers",
              "GivenBack": "rooms given back"}

    def rewind_tagged(self, ins, view):
        cause["now"] = causes[type(ins.then).__name__]
        try:
            return decoder_rewind(self, ins, view)
        finally:
            cause["now"] = None

    def rewind(self, r, rooms, logits, step):
        before = len(self.seqs[r])
        rewind_plain(self, r, rooms, logits, step)
        counts["discarded"][cause["now"]] += before - len(self.seqs[r])

    def stuck_rows(view):
        st, p, state = view.step, view.state.path, view.state
        for r in st.stuck.nonzero().squeeze(1).tolist():
            if not bool(p.in_room[r]):
                counts["stuck"]["between rooms"] += 1
            elif not bool(st.ok[r].any()):
                counts["stuck"]["nothing allowed"] += 1
            elif int(p.n_vertices[r]) >= state.tables.config.max_vertices:
                counts["stuck"]["most vertices"] += 1
            else:
                counts["stuck"]["model ends it where it cannot close"] += 1
                why = close_failure(state, r)
                counts["cannot_close"][why] += 1
                if why == "area under the type's minimum":
                    counts["too_small"][RoomType(int(p.room_type[r])).label] += 1
        return stages.stuck_rows(view)

    def advance(self, tok, logits):
        nonlocal iterations, kept
        for got in advance_plain(self, tok, logits):
            r = next(i for i, s in enumerate(self.rows.slot) if s == got[0] and bool(self.rows.harvested[i]))
            iterations += int(self.rows.it[r])
            per_plan[got[0]] = int(self.rows.it[r])
            kept += len(got[1])
            yield got

    D, R = loop.Decoder, loop.Rows
    rewind_plain, decoder_rewind, advance_plain = R.rewind, D.rewind, D.advance
    saved = {(R, "rewind"): R.rewind, (D, "advance"): D.advance, (D, "rewind"): D.rewind,
             (loop, "STAGES"): loop.STAGES}
    R.rewind, D.advance, D.rewind = rewind, advance, rewind_tagged
    loop.STAGES = tuple(stuck_rows if s is stages.stuck_rows else s for s in loop.STAGES)
    try:
        generate(model, prompts, decoding="constrained", batch_size=64, progress=False)
    finally:
        for (cls, name), fn in saved.items():
            setattr(cls, name, fn)
    its = np.array([per_plan[i] for i in range(len(prompts))])
    vertices = np.array([len(p.boundary) for p in prompts])
    share = lambda c: {k: {"n": v, "of_iterations_pct": round(100 * v / iterations, 1)} for k, v in c.items()}
    return {"iterations": iterations, "kept_tokens_with_prompts": kept,
            "discarded_tokens": share(counts["discarded"]), "stuck": dict(counts["stuck"]),
            "cannot_close": dict(counts["cannot_close"].most_common()),
            "too_small_by_type": dict(counts["too_small"].most_common()),
            "iterations_per_plan": {"median": int(np.median(its)), "p90": int(np.percentile(its, 90)),
                                    "most": int(its.max()),
                                    "rank_correlation_with_boundary_vertices": round(rank_correlation(its, vertices), 3)}}


def rank_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's: the correlation of the ranks (ties ranked in order, enough for a hint)."""
    rank = lambda x: np.argsort(np.argsort(x, kind="stable"), kind="stable")
    return float(np.corrcoef(rank(a), rank(b))[0, 1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--split", default="valid")
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--models", default="ce,ergo")
    a = ap.parse_args()
    torch.set_num_threads(1)
    prompts = read_split(a.split, limit=a.n)
    for name in a.models.split(","):
        print(json.dumps({"model": name, "split": a.split, "prompts": len(prompts),
                          **measure(load_model(name), prompts)}))


if __name__ == "__main__":
    main()
