import random

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ergoshort.training import augment
from ergoshort.core import tokens as tk
from ergoshort.core.tokens import (BOS, BOUNDARY, COORD_BASE, DOOR, EOS, PAD, PARSE_ERRORS, VOCAB_SIZE,
                                   ParseError, coord_token, decode, encode, encode_ids, indices,
                                   room_token, try_decode)
from synthetic import guillotine_plan, l_shaped_plan

plans = st.builds(lambda seed, n: guillotine_plan(random.Random(seed), n),
                  st.integers(0, 10 ** 6), st.integers(1, 9))


def test_vocabulary_layout():
    assert VOCAB_SIZE == 5 + 13 + 256
    assert room_token(12) == COORD_BASE - 1 and coord_token(255) == VOCAB_SIZE - 1


def test_indices_follow_docs_sequence_md():
    e = encode(l_shaped_plan())
    ids = e.ids.tolist()
    assert ids[0] == BOS and ids[1] == BOUNDARY and ids[-1] == EOS
    assert e.xy[2:6].tolist() == [1, 2, 1, 2] and e.vertex[2:6].tolist() == [1, 1, 2, 2]
    door = ids.index(DOOR)
    assert e.vertex[door] == 0 and e.vertex[door + 1: door + 5].tolist() == [1, 1, 2, 2]
    coord = e.ids >= COORD_BASE
    assert (e.xy[~coord] == 0).all() and (e.vertex[~coord] == 0).all() and (e.xy[coord] > 0).all()


@settings(max_examples=200, deadline=None)
@given(plans)
def test_round_trip(plan):
    assert decode(encode(plan).ids, plan.id) == plan


@settings(max_examples=100, deadline=None)
@given(plans, st.integers(0, 3), st.sampled_from(["x", "y", "xy"]), st.integers(0, 99))
def test_round_trip_of_augmented_plans(plan, k, axis, seed):
    for p in (augment.rotate(plan, k), augment.mirror(plan, axis), augment.permute_rooms(plan, random.Random(seed))):
        assert decode(encode(p).ids, p.id) == p


def test_padding_after_eos_is_ignored():
    ids = encode_ids(l_shaped_plan("L")) + [PAD] * 7
    assert decode(ids, "L") == l_shaped_plan("L")


def _body():
    return encode_ids(l_shaped_plan())


@pytest.mark.parametrize("ids, code", [
    ([], "empty"),
    ([PAD, PAD], "empty"),
    ([BOUNDARY, EOS], "missing_bos"),
    (_body()[:-1], "missing_eos"),
    (_body() + [BOS], "after_eos"),
    ([BOS, coord_token(1), EOS], "misplaced_token"),
    ([BOS, BOUNDARY] + [coord_token(3)] * 6 + [PAD] + _body()[8:], "misplaced_token"),
    ([BOS, DOOR] + [coord_token(1)] * 4 + [EOS], "missing_boundary"),
    ([BOS, EOS], "missing_boundary"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 6 + [room_token(0)] + [coord_token(1)] * 6 + [EOS], "missing_door"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 6 + [EOS], "missing_door"),
    (_body()[:-1] + [DOOR] + [coord_token(1)] * 4 + [EOS], "misplaced_token"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 7 + [DOOR] + [coord_token(1)] * 4 + [EOS], "odd_coordinates"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 6 + [DOOR] + [coord_token(1)] * 6 + [EOS], "door_points"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 4 + [DOOR] + [coord_token(1)] * 4 + [EOS], "too_few_vertices"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 6 + [DOOR] + [coord_token(1)] * 4 + [room_token(2)] + [coord_token(1)] * 4 + [EOS], "too_few_vertices"),
    ([BOS, BOUNDARY] + [coord_token(1)] * 6 + [DOOR] + [coord_token(1)] * 4 + [EOS], "no_rooms"),
    ([BOS, VOCAB_SIZE, EOS], "unknown_token"),
    ([BOS, -1, EOS], "unknown_token"),
])
def test_every_parse_error_reason(ids, code):
    with pytest.raises(ParseError) as e:
        decode(ids)
    assert e.value.code == code, str(e.value)


@settings(max_examples=500, deadline=None)
@given(st.lists(st.integers(0, VOCAB_SIZE - 1), max_size=60), st.booleans())
def test_fuzz_decode_gives_a_plan_or_a_parse_error(ids, framed):
    if framed:
        ids = [BOS, BOUNDARY] + ids + [EOS]
    _plan_or_error_and_round_trip(ids)


def _plan_or_error_and_round_trip(ids):
    """decode gives a plan that encodes back to the same tokens, or a ParseError with a known
    code, and try_decode says the same (keeping the ids of what did not parse)."""
    got = try_decode(ids, "f")
    try:
        plan = decode(ids, "f")
    except ParseError as e:
        assert e.code in PARSE_ERRORS and got.code == e.code and got.plan is None
        assert list(got.ids) == [int(t) for t in ids] or ids[-1] == PAD
        return
    assert encode_ids(plan) == [int(t) for t in ids]
    assert got.plan == plan and got.error is None


@settings(max_examples=200, deadline=None)
@given(plans, st.data())
def test_fuzz_mutated_real_shaped_sequences(plan, data):
    ids = encode_ids(plan)
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(ids) - 1))
        ids[i] = data.draw(st.integers(0, VOCAB_SIZE - 1))
    _plan_or_error_and_round_trip(ids)


def test_vectorised_indices_on_a_batch():
    a = encode(l_shaped_plan())
    b = encode(guillotine_plan(random.Random(3)))
    n = max(len(a.ids), len(b.ids))
    batch = np.stack([np.pad(a.ids, (0, n - len(a.ids))), np.pad(b.ids, (0, n - len(b.ids)))])
    xy, v = indices(batch)
    assert (xy[0, :len(a.ids)] == a.xy).all() and (v[1, :len(b.ids)] == b.vertex).all()


def test_one_index_rule_for_numpy_torch_and_incremental_decoding():
    import torch
    from synthetic import guillotine_plan
    ids = np.array(tk.encode_ids(guillotine_plan(random.Random(2), 5)))
    xy, vx = tk.indices(ids)
    txy, tvx = tk.indices(torch.from_numpy(ids))
    assert (txy.numpy() == xy).all() and (tvx.numpy() == vx).all()
    run = tk.coordinate_runs(ids)
    assert [tk.next_indices(int(r)) for r in run] == list(zip(xy.tolist(), vx.tolist()))


def test_sequence_length_counts_what_encode_writes():
    from synthetic import guillotine_plan
    for seed in range(5):
        p = guillotine_plan(random.Random(seed), 3 + seed)
        assert tk.sequence_length(len(p.boundary), [len(r.polygon) for r in p.rooms]) == len(tk.encode_ids(p))
