"""The decoder's stage contract: a rewind leaves a row's state as a fresh replay of its
shortened sequence would, stages write nothing, and a new rule is one function in the list."""
import random

import pytest
import torch

from ergoshort.core import tokens as tk
from ergoshort.decoding import PlanState, stages
from ergoshort.decoding.loop import Decoder
from ergoshort.core.plan import RoomType
from synthetic import rect

LEFT = 300
BOUNDARIES = [rect(0, 0, 100, 100), rect(0, 0, 160, 90), [(0, 0), (120, 0), (120, 60), (60, 60), (60, 120), (0, 120)]]


def row_state(s: PlanState, r: int) -> dict:
    """What a rewind must restore of row r, as plain values: its free cells, rooms, the room it
    is writing (its vertices and the lattice it traced, where it is in one)."""
    st, p = s.state, s.state.path
    out = {"free": st.free[r].clone(), "counts": st.counts[r].tolist(), "n_rooms": int(st.n_rooms[r]),
           "done": bool(st.done[r]), "history": [(t, i.clone()) for i, t, _ in st.history[r]],
           "in_room": bool(p.in_room[r]), "n_coord": int(p.n_coord[r])}
    if out["in_room"]:             # the path's fields as far as the room has written them
        written = ["room_type"] + ["first_x", "first_y", "prev_x", "prev_y"] * (out["n_coord"] >= 2) \
            + ["pending_x"] * (out["n_coord"] % 2 == 1)
        for name in written:
            out[name] = int(getattr(p, name)[r])
        out["visited"], out["winding"] = p.visited[r].clone(), p.winding[r].clone()
    return out


def same(a: dict, b: dict) -> bool:
    if a.keys() != b.keys():
        return False
    for k in a:
        x, y = a[k], b[k]
        if k == "history":
            if [t for t, _ in x] != [t for t, _ in y] or not all(torch.equal(i, j) for (_, i), (_, j) in zip(x, y)):
                return False
        elif isinstance(x, torch.Tensor):
            if not torch.equal(x, y):
                return False
        elif x != y:
            return False
    return True


def random_decodings(n: int, steps: int, seed: int):
    """`n` rows decoded by random allowed tokens, each rewound by a random depth at random
    points (and wherever it is stuck). Returns the stepper and each row's token sequence."""
    rng = random.Random(seed)
    s = PlanState([BOUNDARIES[i % len(BOUNDARIES)] for i in range(n)], "cpu", plausible=False, last_region=False)
    seqs, marks = [[] for _ in range(n)], [[] for _ in range(n)]
    remaining = torch.full((n,), LEFT)
    for _ in range(steps):
        ok, stuck = s.allowed(remaining)
        tok = torch.full((n,), tk.PAD)
        for r in range(n):
            if bool(s.state.done[r]):
                continue
            rooms = len(marks[r])
            if rooms and (bool(stuck[r]) or rng.random() < 0.03):
                depth = rng.randint(1, rooms)
                s.rewind(r, depth)
                cut = marks[r][-depth]
                seqs[r], marks[r] = seqs[r][:cut], marks[r][:-depth]
                allowed = s.between_rooms(torch.tensor([r]), remaining)[0].nonzero().squeeze(1).tolist()
            else:
                allowed = ok[r].nonzero().squeeze(1).tolist()
            tok[r] = rng.choice(allowed) if allowed else tk.EOS
        for r, t in enumerate(tok.tolist()):
            if t != tk.PAD:
                if tk.is_room_type(torch.tensor(t)):
                    marks[r].append(len(seqs[r]))
                seqs[r].append(t)
        s.update(tok)
    return s, seqs


def replayed(seqs, n: int) -> list[dict]:
    """Each row's state after a fresh replay of its sequence (rows of one batch; a row's state
    is read when its sequence is used up)."""
    s = PlanState([BOUNDARIES[i % len(BOUNDARIES)] for i in range(n)], "cpu", plausible=False, last_region=False)
    out = [None] * n
    for k in range(max(map(len, seqs)) + 1):
        for r in range(n):
            if len(seqs[r]) == k:
                out[r] = row_state(s, r)
        s.allowed(torch.full((n,), LEFT))
        s.update(torch.tensor([seqs[r][k] if k < len(seqs[r]) else tk.PAD for r in range(n)]))
    return out


@pytest.mark.slow
def test_a_rewound_row_is_the_replay_of_its_shortened_sequence():
    n = 200
    s, seqs = random_decodings(n, 90, seed=7)
    want = replayed(seqs, n)
    rewound_rooms = sum(len(q) for q in seqs)
    assert rewound_rooms > 0
    moved = [r for r in range(n) if not same(row_state(s, r), want[r])]
    assert not moved, f"rows {moved[:5]} differ from their replay"


def test_the_loop_runs_the_declared_stages_in_order(monkeypatch):
    """A new rule is one function in the list: here a stage that forbids bathrooms (EOS where
    nothing else is left), added after the masks' stages, holds at every draw: an observer
    right after the sampler sees no bathroom chosen; and each iteration calls the stages in
    the list's order."""
    from ergoshort.apps.demo import demo_prompts
    from ergoshort.generation.generate import generate
    from ergoshort.training.model import load_model
    bathroom = tk.room_token(RoomType.BATHROOM)
    calls, drawn = [], []

    def no_bathroom(view):
        calls.append("no_bathroom")
        ok = view.step.ok.clone()
        ok[:, bathroom] = False
        ok[~ok.any(1), tk.EOS] = True
        return [stages.Allow(torch.arange(len(ok)), ok)]

    def observer(view):
        calls.append("observer")
        drawn.extend(view.tok.tolist())
        return []

    listed = list(stages.STAGES)
    listed.insert(listed.index(stages.end_stuck) + 1, no_bathroom)
    listed.insert(listed.index(stages.sample) + 1, observer)
    monkeypatch.setattr("ergoshort.decoding.loop.STAGES", tuple(listed))
    recs = generate(load_model("ce"), demo_prompts()[:2], decoding="constrained", batch_size=2, progress=False)
    assert all(r.plan is not None for r in recs)
    assert calls[:4] == ["no_bathroom", "observer"] * 2
    assert drawn and bathroom not in drawn


def test_stages_write_nothing_they_return_instructions():
    """Running every stage on a view leaves the rows' state as it was: only the loop applies."""
    s = PlanState([rect(0, 0, 100, 100)], "cpu")
    s.allowed(torch.tensor([LEFT]))
    before = row_state(s, 0)
    view = s.view(torch.tensor([tk.EOS]), torch.zeros(1, tk.VOCAB_SIZE), torch.tensor([LEFT]))
    view.late = torch.tensor([False])
    for stage in stages.STAGES:
        out = stage(view)
        assert isinstance(out, list)
        assert same(row_state(s, 0), before), stage.__name__
