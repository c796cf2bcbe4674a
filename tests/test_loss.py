import random

import pytest
import torch

from ergoshort.core import tokens as tk
from ergoshort.training.loss import (ErgonomicObjective, ergonomic_loss, expected_coordinate,
                                     soft_distance, unpack)
from ergoshort.core.plan import FloorPlan, FrontDoor, Room, RoomType as T
from reference_loss import objective as ref_objective, parse, plan_loss, v_bar
from synthetic import guillotine_plan, l_shaped_plan, rect


def batch(plans):
    seqs = [tk.encode_ids(p) for p in plans]
    n = max(map(len, seqs))
    return torch.tensor([s + [tk.PAD] * (n - len(s)) for s in seqs])


def make(*rooms, door=((0, 2), (0, 8))):
    return FloorPlan(rect(0, 0, 250, 250), FrontDoor(*door), tuple(Room(t, rect(*b)) for t, b in rooms), "e")


EDGE_CASES = [
    make((T.ENTRANCE, (0, 0, 10, 10)), (T.LIVING, (10, 0, 60, 60)), (T.BATHROOM, (60, 0, 80, 20))),   # no kitchen
    make((T.ENTRANCE, (0, 0, 10, 10)), (T.KITCHEN, (20, 0, 30, 10)), (T.KITCHEN, (90, 90, 99, 99)),
         (T.DINING, (20, 30, 30, 40))),                                                                # two kitchens
    make((T.ENTRANCE, (0, 0, 10, 10)), (T.ENTRANCE, (40, 40, 50, 50)), (T.BATHROOM, (60, 0, 70, 9))),  # two entrances
    make((T.BALCONY, (0, 0, 10, 10)), (T.BATHROOM, (10, 0, 20, 10)), (T.STORAGE, (30, 30, 40, 40))),   # lonely balcony
    make((T.BALCONY, (0, 0, 10, 10)), (T.LIVING, (13, 0, 40, 10)), (T.MASTER, (0, 50, 20, 60))),
    make((T.STORAGE, (0, 0, 10, 10)), (T.WALL_IN, (10, 0, 20, 10))),                                   # nothing applies
    l_shaped_plan(),
]


def _rand_logits(ids, seed, peaked=True, dtype=torch.float64):
    g = torch.Generator().manual_seed(seed)
    logits = torch.randn(*ids.shape, tk.VOCAB_SIZE, generator=g, dtype=dtype)
    if peaked:   # make the model's argmax the next ground-truth token (offset a little), mostly
        nxt = ids[:, 1:]
        off = torch.randint(-2, 3, nxt.shape, generator=g)
        tgt = torch.where(nxt >= tk.COORD_BASE, (nxt + off).clamp(tk.COORD_BASE, tk.VOCAB_SIZE - 1), nxt)
        logits[:, :-1].scatter_add_(2, tgt[..., None], torch.full(tgt.shape + (1,), 6.0, dtype=dtype))
    return logits


def test_ground_truth_loss_matches_the_reference_on_edge_cases():
    ids = batch(EDGE_CASES)
    le, applies = ergonomic_loss(ids, dtype=torch.float64)
    for b, p in enumerate(EDGE_CASES):
        ref = plan_loss(*parse(tk.encode_ids(p), torch.float64), 10.0)
        if ref is None:
            assert not applies[b]
        else:
            assert applies[b] and float(le[b]) == pytest.approx(float(ref), abs=1e-5)


@pytest.mark.parametrize("seed", [0, 1])
def test_objective_matches_the_reference_on_edge_cases(seed):
    ids = batch(EDGE_CASES)
    logits = _rand_logits(ids, seed)
    out = ErgonomicObjective()(logits, ids)
    ref, parts = ref_objective(logits, ids)
    assert float(out.loss) == pytest.approx(float(ref), abs=1e-5)
    for b, (ce, le, alpha, _) in enumerate(parts):
        assert float(out.ce[b]) == pytest.approx(ce, abs=1e-6)
        assert float(out.alpha[b]) == pytest.approx(alpha, abs=1e-9)
        assert float(out.le[b]) == pytest.approx(le, abs=1e-5)


def test_objective_matches_the_reference_on_synthetic_tilings():
    plans = [guillotine_plan(random.Random(s), 6) for s in range(6)]
    ids = batch(plans)
    logits = _rand_logits(ids, 3)
    out = ErgonomicObjective(gamma=5.0)(logits, ids)
    ref, _ = ref_objective(logits, ids, gamma=5.0)
    assert float(out.loss) == pytest.approx(float(ref), abs=1e-5)


@pytest.mark.rplan
def test_objective_matches_the_reference_on_real_plans(real_plans):
    plans = random.Random(0).sample(real_plans, 4)
    ids = batch(plans)
    logits = _rand_logits(ids, 5)
    out = ErgonomicObjective()(logits, ids)
    ref, parts = ref_objective(logits, ids)
    assert float(out.loss) == pytest.approx(float(ref), abs=1e-5)
    assert sum(p[2] > 0 for p in parts) >= 1          # the ergonomic part was really exercised
    for b, (_, le, _, le_gt) in enumerate(parts):
        assert float(out.le[b]) == pytest.approx(le, abs=1e-5)
        if le_gt is not None:
            assert float(out.le_gt[b]) == pytest.approx(le_gt, abs=1e-5)


def test_expected_coordinate_matches_the_reference_and_its_window():
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(5, tk.VOCAB_SIZE, generator=g, dtype=torch.float64)
    logits[:, tk.COORD_BASE + 100] += 8
    vb, vh, ok = expected_coordinate(logits, 1.0)
    assert ok.all() and (vh == 100).all()
    for k in range(5):
        assert float(vb[k]) == pytest.approx(float(v_bar(logits[k], 1.0)), abs=1e-9)
        assert abs(float(vb[k]) - 100) < 1.0
    logits[0, 0] += 100                                   # argmax not a coordinate
    assert not expected_coordinate(logits, 1.0)[2][0]


def test_soft_distance_limits():
    a = torch.tensor([[0., 0.], [4., 0.], [4., 4.], [0., 4.]], dtype=torch.float64)
    b = a + torch.tensor([7., 1.], dtype=torch.float64)
    true_min = 10 ** 0.5                                             # vertex (4,0) to (7,1)
    assert float(soft_distance(a, b, beta=1000.0)) == pytest.approx(true_min, abs=1e-6)
    assert float(soft_distance(a, b, beta=0.1)) > true_min + 0.5
    shared = b - torch.tensor([3., 1.], dtype=torch.float64)        # shares vertices (4,0), (4,4)
    assert float(soft_distance(a, shared, beta=10.0)) == pytest.approx(0.0, abs=1e-6)
    mask = torch.tensor([True, True, False, False])
    assert float(soft_distance(a, b, 1000.0, b_mask=mask)) == pytest.approx(true_min, abs=1e-6)


def test_gradcheck_through_v_bar():
    plans = [EDGE_CASES[1], EDGE_CASES[4]]
    ids = batch(plans)
    base = _rand_logits(ids, 7)
    obj = ErgonomicObjective(gamma=1.0)

    def f(coord_logits):
        full = base.clone()
        full[..., tk.COORD_BASE:] = coord_logits
        return obj(full, ids).le.sum()

    x = base[..., tk.COORD_BASE:].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(f, (x,), eps=1e-6, atol=1e-5, fast_mode=True)


def test_ergonomic_gradient_reaches_only_the_replaced_positions():
    ids = batch([EDGE_CASES[1]])
    logits = _rand_logits(ids, 2).requires_grad_(True)
    out = ErgonomicObjective(gamma=1.0)(logits, ids)
    out.le.sum().backward()
    g = logits.grad[0].abs().sum(-1)
    pt = unpack(ids)
    top_coord = logits.detach()[0, :-1].argmax(-1) >= tk.COORD_BASE
    rep = pt.is_room_coord[0, 1:] & top_coord
    assert (g[:-1][~rep] == 0).all() and (g[:-1][rep] > 0).any() and g[-1] == 0
    assert (logits.grad[0, :-1][rep][:, : tk.COORD_BASE] == 0).all()    # only coordinate logits


def test_plans_without_terms_get_pure_cross_entropy():
    ids = batch([EDGE_CASES[5]])
    out = ErgonomicObjective()(_rand_logits(ids, 0), ids)
    assert float(out.alpha[0]) == 0 and float(out.loss) == pytest.approx(float(out.ce[0]))


def test_padding_does_not_change_the_loss():
    ids = batch([EDGE_CASES[6]])
    padded = torch.cat([ids, torch.full((1, 9), tk.PAD)], 1)
    logits = _rand_logits(padded, 4)
    a = ErgonomicObjective()(logits[:, : ids.shape[1]], ids)
    b = ErgonomicObjective()(logits, padded)
    assert float(a.loss) == pytest.approx(float(b.loss), abs=1e-9)
