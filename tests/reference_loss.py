"""A deliberately plain, loop-based ergonomic loss straight from the paper's formulas (tests only)."""
from __future__ import annotations

import math

import torch

from ergoshort.core import tokens as tk
from ergoshort.knowledge.ergonomics import BALCONY_NEIGHBOURS, BATHROOM_USERS, KITCHEN_USERS
from ergoshort.core.plan import RoomType as T


def D(r, s, beta):
    """<e, softmin(beta e)> over all vertex pairs; r, s lists of 2-element tensors."""
    e = torch.stack([torch.sqrt(((p - q) ** 2).sum()) for p in r for q in s])
    w = torch.softmax(-beta * e, 0)
    return (e * w).sum()


def softmin_mean(values, beta):
    v = torch.stack(values)
    return (v * torch.softmax(-beta * v, 0)).sum()


def plan_loss(rooms, door, beta):
    """rooms: list of (type, [vertex tensors]); door: [2 vertex tensors]. None when no term applies."""
    by = lambda types: [verts for t, verts in rooms if t in types]
    terms = []
    ent = by((T.ENTRANCE,))
    if ent:
        terms.append(sum(D(r, door, beta) for r in ent) / len(ent))
    for users, targets in ((KITCHEN_USERS, (T.KITCHEN,)), (BATHROOM_USERS, (T.BATHROOM,))):
        us, ts = by(users), by(targets)
        if us and ts:
            terms.append(sum(softmin_mean([D(u, t, beta) for t in ts], beta) for u in us) / len(us))
    balc, nb = by((T.BALCONY,)), by(BALCONY_NEIGHBOURS)
    if balc and nb:
        terms.append(sum(softmin_mean([D(b, n, beta) for n in nb], beta) for b in balc) / len(balc))
    return sum(terms) / len(terms) if terms else None


def parse(ids, dtype):
    plan = tk.decode([int(t) for t in ids])
    rooms = [(r.type, [torch.tensor(p, dtype=dtype) for p in r.polygon]) for r in plan.rooms]
    door = [torch.tensor(p, dtype=dtype) for p in plan.door.points]
    return rooms, door


def v_bar(logits_row, sigma):
    coord = logits_row[tk.COORD_BASE:]
    p = torch.softmax(logits_row, 0)[tk.COORD_BASE:]
    v_hat = int(coord.argmax())
    num = den = 0
    for j in range(len(coord)):
        g = math.exp(-((j - v_hat) ** 2) / (2 * sigma ** 2)) / (sigma * math.sqrt(2 * math.pi))
        num = num + g * p[j] * j
        den = den + g * p[j]
    return num / den


def objective(logits, ids, beta=10.0, sigma=1.0, gamma=30.0):
    """Returns the batch loss and per-plan (ce, le, alpha) lists, loop by loop."""
    totals, parts = [], []
    for b in range(ids.shape[0]):
        seq = [int(t) for t in ids[b]]
        n = len(seq)
        while seq[n - 1] == tk.PAD:
            n -= 1
        ce = torch.nn.functional.cross_entropy(logits[b, : n - 1].double(), ids[b, 1:n])
        rooms, door = parse(seq[:n], logits.dtype)
        le_gt = plan_loss(rooms, door, beta)
        # where each room-vertex coordinate sits in the sequence
        where, r = [], -1
        seg = None
        for t in range(n):
            tok = seq[t]
            if tok in (tk.BOUNDARY, tk.DOOR) or tk.ROOM_BASE <= tok < tk.COORD_BASE:
                seg, k = tok, 0
                if tk.ROOM_BASE <= tok < tk.COORD_BASE:
                    r += 1
            elif tok >= tk.COORD_BASE:
                if tk.ROOM_BASE <= seg < tk.COORD_BASE:
                    where.append((t, r, k // 2, k % 2))
                k += 1
        les = []
        if le_gt is not None:
            for t, r, i, axis in where:
                row = logits[b, t - 1]
                if int(row.argmax()) < tk.COORD_BASE:
                    continue
                vb = v_bar(row, sigma)
                new_rooms = [(ty, list(vs)) for ty, vs in rooms]
                p = new_rooms[r][1][i].clone()
                p = torch.stack([vb if axis == 0 else p[0], vb if axis == 1 else p[1]])
                new_rooms[r][1][i] = p
                les.append(plan_loss(new_rooms, door, beta))
        if le_gt is None or not les:
            alpha, le = 0.0, torch.zeros((), dtype=logits.dtype)
        else:
            alpha = min(max(float(le_gt) / gamma, 0.0), 1.0)
            le = sum(les) / len(les)
        totals.append((1 - alpha) * ce + alpha * le)
        parts.append((float(ce), float(le), alpha, None if le_gt is None else float(le_gt)))
    return sum(totals) / len(totals), parts
