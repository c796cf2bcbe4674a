"""The differentiable ergonomic loss (paper section 4), batched on the logits' device.

Soft distance between rooms r, s: D(r, s) = <e, softmin(beta e)> over all vertex pairs. Sets of
vertex pairs are kept in log space as (log Z, log N) with Z = sum exp(-beta e) and
N = sum e exp(-beta e), so D = exp(log N - log Z) and two sets combine by logaddexp: that lets a
single replaced vertex be swapped in without recomputing (or subtracting) the rest of the room.

Ground-truth plans are unpacked once into padded vertex tensors: slot 0..R-1 rooms, slot R the
front door. Every quantity is in grid units (gamma = 30 is in grid units).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from ..core import tokens as tk
from ..knowledge.ergonomics import BALCONY_NEIGHBOURS, BATHROOM_USERS, KITCHEN_USERS
from ..core.plan import RoomType as T

DOOR_SLOT_TYPE = len(T)          # type id given to the door slot
_NEG = float("-inf")


def _type_mask(types: torch.Tensor, allowed) -> torch.Tensor:
    return torch.isin(types, torch.tensor([int(t) for t in allowed], device=types.device))


def _safe_norm(d: torch.Tensor) -> torch.Tensor:
    # |d| with a zero gradient (not NaN) where two vertices coincide
    return (d * d).sum(-1).clamp_min(1e-24).sqrt()


def _log_stats(e: torch.Tensor, mask: torch.Tensor, beta: float, dim: int = -1):
    """(log Z, log N) of the pair set along `dim`, masked pairs excluded (-inf when empty).
    Shifted by the set's smallest distance m: Z = exp(-beta m) sum w, N = exp(-beta m) sum e w
    with w = exp(-beta (e - m)) <= 1, so one exp pass over the pairs and logs only of the sums."""
    big = torch.finfo(e.dtype).max
    m = torch.where(mask, e, big).amin(dim, keepdim=True)
    d = torch.where(mask, e - m, 0.0)        # masked entries stay finite (no inf * 0 in backward)
    w = torch.where(mask, torch.exp(-beta * d), 0.0)
    z = w.sum(dim)
    n = (w * e).sum(dim)
    empty = z == 0
    shift = -beta * torch.where(empty, 0.0, m.squeeze(dim))
    log_z = torch.where(empty, _NEG, shift + torch.log(torch.where(empty, 1.0, z)))
    log_n = torch.where(empty | (n == 0), _NEG, shift + torch.log(torch.where(n == 0, 1.0, n)))
    return log_z, log_n


def _ratio(log_n, log_z):
    return torch.where(torch.isfinite(log_z), torch.exp(log_n - log_z), torch.zeros_like(log_z))


def soft_distance(a: torch.Tensor, b: torch.Tensor, beta: float = 10.0,
                  a_mask: torch.Tensor | None = None, b_mask: torch.Tensor | None = None) -> torch.Tensor:
    """D(r, s) for padded vertex sets a (..., Va, 2) and b (..., Vb, 2); masks (..., V) mark real
    vertices. Returns (...). Two rooms sharing a vertex give 0 as beta grows.

    >>> sq = torch.tensor([[0., 0.], [1., 0.], [1., 1.], [0., 1.]])
    >>> round(float(soft_distance(sq, sq + torch.tensor([3., 0.]), beta=50.0)), 4)
    2.0
    """
    a_mask = torch.ones(a.shape[:-1], dtype=torch.bool, device=a.device) if a_mask is None else a_mask
    b_mask = torch.ones(b.shape[:-1], dtype=torch.bool, device=b.device) if b_mask is None else b_mask
    e = _safe_norm(a[..., :, None, :] - b[..., None, :, :])
    m = a_mask[..., :, None] & b_mask[..., None, :]
    lz, ln = _log_stats(e.flatten(-2), m.flatten(-2), beta)
    return _ratio(ln, lz)


# --- ground truth unpacking ---------------------------------------------------------------

@dataclass
class PlanTensors:
    verts: torch.Tensor      # (B, S, V, 2) float, S = rooms + door slot
    vmask: torch.Tensor      # (B, S, V) bool
    types: torch.Tensor      # (B, S) long; DOOR_SLOT_TYPE on the door slot, -1 on padding
    slot: torch.Tensor       # (B, L) slot of each coordinate token (-1 elsewhere / boundary)
    vertex: torch.Tensor     # (B, L) 0-based vertex of each coordinate token (-1 elsewhere)
    axis: torch.Tensor       # (B, L) 0 for x, 1 for y (-1 elsewhere)
    is_room_coord: torch.Tensor  # (B, L) coordinate of a room vertex


def unpack(ids: torch.Tensor, dtype=torch.float32) -> PlanTensors:
    """Padded room and door vertex tensors from a batch of well-formed sequences."""
    B, L = ids.shape
    dev = ids.device
    is_seg = tk.is_segment_start(ids)
    seg = torch.cumsum(is_seg.long(), 1) - 1                      # 0 boundary, 1 door, 2.. rooms
    xy, vtx = tk.indices(ids)
    coord = xy > 0
    n_rooms = tk.is_room_type(ids).sum(1)
    R = int(n_rooms.max()) if B else 0
    slot = torch.where(seg >= 2, seg - 2, torch.where(seg == 1, torch.full_like(seg, R), -1))
    slot = torch.where(coord & (seg >= 1), slot, -1)
    V = int(vtx.max()) if ids.numel() else 0
    V = max(V, 2)
    S = R + 1
    verts = torch.zeros(B, S, V, 2, dtype=dtype, device=dev)
    vmask = torch.zeros(B, S, V, dtype=torch.bool, device=dev)
    sel = slot >= 0
    b_idx = torch.arange(B, device=dev)[:, None].expand(B, L)[sel]
    s_idx, v_idx, a_idx = slot[sel], vtx[sel] - 1, xy[sel] - 1
    verts[b_idx, s_idx, v_idx, a_idx] = (ids[sel] - tk.COORD_BASE).to(dtype)
    vmask[b_idx, s_idx, v_idx] = True
    types = torch.full((B, S), -1, dtype=torch.long, device=dev)
    room_tok = tk.is_room_type(ids)
    rb = torch.arange(B, device=dev)[:, None].expand(B, L)[room_tok]
    types[rb, (seg - 2)[room_tok]] = ids[room_tok] - tk.ROOM_BASE
    types[:, R] = DOOR_SLOT_TYPE
    return PlanTensors(verts, vmask, types, slot, torch.where(sel, vtx - 1, -1),
                       torch.where(sel, xy - 1, -1), sel & (seg >= 2))


# --- ergonomic loss from a room-distance matrix -------------------------------------------

def _soft_min_mean(D, users, targets, beta):
    """Mean over users of the soft minimum (softmin-weighted distance) over targets; and whether
    it applies. D (M, S, S), users/targets (M, S) bool."""
    logits = torch.where(targets[:, None, :], -beta * D, _NEG)
    w = torch.softmax(logits, -1)
    w = torch.where(targets[:, None, :], w, 0.0)
    per_user = (w * torch.where(targets[:, None, :], D, 0.0)).sum(-1)
    n_users = users.sum(-1)
    ok = (n_users > 0) & targets.any(-1)
    val = torch.where(users, per_user, 0.0).sum(-1) / n_users.clamp_min(1)
    return torch.where(ok, val, 0.0), ok


def loss_from_distances(D: torch.Tensor, types: torch.Tensor, beta: float = 10.0):
    """L_E per plan from its (M, S, S) soft room distances (door in the last slot).
    Returns (L_E, terms (M, 4), applicable (M, 4)); L_E is 0 where no term applies."""
    entr = types == T.ENTRANCE
    door = types == DOOR_SLOT_TYPE
    n_e = entr.sum(-1)
    d_door = (D * door[:, None, :]).sum(-1)                     # D(r, door) per room
    l_entr = torch.where(entr, d_door, 0.0).sum(-1) / n_e.clamp_min(1)
    ok_entr = n_e > 0
    l_kit, ok_kit = _soft_min_mean(D, _type_mask(types, KITCHEN_USERS), types == T.KITCHEN, beta)
    l_bath, ok_bath = _soft_min_mean(D, _type_mask(types, BATHROOM_USERS), types == T.BATHROOM, beta)
    l_balc, ok_balc = _soft_min_mean(D, types == T.BALCONY, _type_mask(types, BALCONY_NEIGHBOURS), beta)
    terms = torch.stack([torch.where(ok_entr, l_entr, 0.0), l_kit, l_bath, l_balc], -1)
    ok = torch.stack([ok_entr, ok_kit, ok_bath, ok_balc], -1)
    n = ok.sum(-1)
    le = torch.where(ok, terms, 0.0).sum(-1) / n.clamp_min(1)
    return le, terms, ok


def _pair_row_stats(pt: PlanTensors, beta: float):
    """Per (plan, room a, room s, vertex i of a): (log Z, log N) over the vertices of s."""
    v, m = pt.verts, pt.vmask
    e = _safe_norm(v[:, :, None, :, None, :] - v[:, None, :, None, :, :])     # (B, S, S, Va, Vb)
    mm = m[:, :, None, :, None] & m[:, None, :, None, :]
    return _log_stats(e, mm, beta)                                             # (B, S, S, Va)


def distance_matrix(pt: PlanTensors, beta: float = 10.0):
    lz, ln = _pair_row_stats(pt, beta)
    return _ratio(torch.logsumexp(ln, -1), torch.logsumexp(lz, -1)), (lz, ln)


def ergonomic_loss(ids: torch.Tensor, beta: float = 10.0, dtype=torch.float32):
    """L_E of ground-truth plans given as (B, L) token ids. Returns (L_E, applicable) with
    applicable False where no term applies (L_E is 0 there, not a cost)."""
    pt = unpack(ids, dtype)
    D, _ = distance_matrix(pt, beta)
    le, _, ok = loss_from_distances(D, pt.types, beta)
    return le, ok.any(-1)


# --- v-bar --------------------------------------------------------------------------------

def expected_coordinate(logits: torch.Tensor, sigma: float = 1.0):
    """v-bar: expectation of the coordinate distribution in a Gaussian window (width sigma, in
    grid units) around the most likely coordinate. logits (..., VOCAB). Returns (v_bar, v_hat,
    top_is_coord): v_hat is the argmax over the whole vocabulary, and v-bar only means something
    where that argmax is a coordinate token."""
    top = logits.argmax(-1)
    top_is_coord = top >= tk.COORD_BASE
    coord_logits = logits[..., tk.COORD_BASE:]
    v = torch.arange(coord_logits.shape[-1], device=logits.device, dtype=logits.dtype)
    v_hat = (top - tk.COORD_BASE).clamp_min(0).to(logits.dtype)
    w = torch.softmax(coord_logits - (v - v_hat[..., None]) ** 2 / (2 * sigma ** 2), -1)
    return (w * v).sum(-1), v_hat, top_is_coord


# --- the objective ------------------------------------------------------------------------

@dataclass
class ObjectiveOutput:
    loss: torch.Tensor        # scalar to backpropagate
    ce: torch.Tensor          # (B,) token-mean cross-entropy per plan
    le: torch.Tensor          # (B,) L_E averaged over the replacements (0 where none)
    alpha: torch.Tensor       # (B,) clamp(L_E(gt) / gamma, 0, 1); 0 where L_E does not apply
    le_gt: torch.Tensor       # (B,) L_E of the ground truth
    n_replacements: torch.Tensor  # (B,)

    def logs(self) -> dict:
        return {"loss": float(self.loss.detach()), "ce": float(self.ce.detach().mean()), "le": float(self.le.detach().mean()),
                "alpha": float(self.alpha.detach().mean()), "le_gt": float(self.le_gt.detach().mean())}


def cross_entropy_per_plan(logits: torch.Tensor, ids: torch.Tensor) -> torch.Tensor:
    """Token-mean CE per plan; logits at t-1 predict token t; PAD targets ignored."""
    tgt = ids[:, 1:]
    ce = F.cross_entropy(logits[:, :-1].transpose(1, 2).float(), tgt, reduction="none")
    m = (tgt != tk.PAD).float()
    return (ce * m).sum(1) / m.sum(1).clamp_min(1)


class ErgonomicObjective:
    """L = (1 - alpha) CE + alpha L_E per plan, averaged over the batch (paper section 4).

    L_E is averaged over single-token replacements: each room-vertex coordinate of the ground
    truth whose prediction (argmax at the previous position) is a coordinate is replaced by
    v-bar, and L_E of that modified plan is computed; gradients reach the logits only there."""

    def __init__(self, beta: float = 10.0, sigma: float = 1.0, gamma: float = 30.0):
        self.beta, self.sigma, self.gamma = beta, sigma, gamma

    def __call__(self, logits: torch.Tensor, ids: torch.Tensor) -> ObjectiveOutput:
        ce = cross_entropy_per_plan(logits, ids)
        dtype = torch.float64 if logits.dtype == torch.float64 else torch.float32
        B = ids.shape[0]
        pt = unpack(ids, dtype)
        with torch.no_grad():
            D, (lz, ln) = distance_matrix(pt, self.beta)
            le_gt, _, ok = loss_from_distances(D, pt.types, self.beta)
            applies = ok.any(-1)
            alpha = torch.where(applies, (le_gt / self.gamma).clamp(0, 1), 0.0)
            # (log Z, log N) of each (a, s) pair set without row i of room a (prefix + suffix)
            excl_z = _exclusive_logsumexp(lz)
            excl_n = _exclusive_logsumexp(ln)

        # replacement positions: room-vertex coordinates whose prediction is a coordinate
        pred = logits[:, :-1]
        top_coord = pred.detach().argmax(-1) >= tk.COORD_BASE
        rep = pt.is_room_coord[:, 1:] & top_coord & applies[:, None]
        b_k, t_k = rep.nonzero(as_tuple=True)
        n_rep = torch.zeros(B, dtype=dtype, device=ids.device).index_add_(
            0, b_k, torch.ones_like(b_k, dtype=dtype))
        le = torch.zeros(B, dtype=dtype, device=ids.device)
        if b_k.numel():
            v_bar, _, _ = expected_coordinate(pred[b_k, t_k].to(dtype), self.sigma)
            pos = t_k + 1
            a_k, i_k, ax_k = pt.slot[b_k, pos], pt.vertex[b_k, pos], pt.axis[b_k, pos]
            p_old = pt.verts[b_k, a_k, i_k]                                          # (K, 2)
            onehot = F.one_hot(ax_k, 2).to(dtype)
            p_new = p_old * (1 - onehot) + v_bar[:, None] * onehot
            q, qm = pt.verts[b_k], pt.vmask[b_k]                                     # (K, S, V, 2)
            e = _safe_norm(p_new[:, None, None, :] - q)                             # (K, S, V)
            rz, rn = _log_stats(e, qm, self.beta)                                   # (K, S)
            ez, en = excl_z[b_k, a_k, :, i_k], excl_n[b_k, a_k, :, i_k]             # (K, S)
            d_new = _ratio(torch.logaddexp(en, rn), torch.logaddexp(ez, rz))        # D(a, s), (K, S)
            S = D.shape[1]
            row = F.one_hot(a_k, S).bool()                                           # (K, S)
            Dk = D[b_k].clone()
            Dk = torch.where(row[:, :, None], d_new[:, None, :], Dk)
            Dk = torch.where(row[:, None, :], d_new[:, :, None], Dk)
            le_k, _, _ = loss_from_distances(Dk, pt.types[b_k], self.beta)
            le = le.index_add(0, b_k, le_k) / n_rep.clamp_min(1)
        alpha = torch.where(n_rep > 0, alpha, 0.0)
        total = ((1 - alpha) * ce.to(dtype) + alpha * le).mean()
        return ObjectiveOutput(total, ce, le, alpha, le_gt, n_rep)


def _exclusive_logsumexp(x: torch.Tensor) -> torch.Tensor:
    """For each index i of the last axis, logsumexp over all other indices (stable, no subtraction)."""
    pad = torch.full_like(x[..., :1], _NEG)
    prefix = torch.cat([pad, torch.logcumsumexp(x, -1)[..., :-1]], -1)
    suffix = torch.cat([torch.logcumsumexp(x.flip(-1), -1).flip(-1)[..., 1:], pad], -1)
    return torch.logaddexp(prefix, suffix)


class CrossEntropyObjective:
    """The baseline: the same per-plan token-mean CE, averaged over the batch."""

    def __call__(self, logits: torch.Tensor, ids: torch.Tensor) -> ObjectiveOutput:
        ce = cross_entropy_per_plan(logits, ids)
        z = torch.zeros_like(ce)
        return ObjectiveOutput(ce.mean(), ce, z, z, z, z)


def make_objective(name: str, beta: float = 10.0, sigma: float = 1.0, gamma: float = 30.0):
    if name == "ce":
        return CrossEntropyObjective()
    if name == "ergo":
        return ErgonomicObjective(beta, sigma, gamma)
    raise ValueError(f"unknown objective {name!r}: use 'ce' or 'ergo'")
