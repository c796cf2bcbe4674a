"""Batched decoding with the KV cache: greedy (the paper's), sampling, and constrained decoding.

Prompts are the ground-truth boundary and front door (the paper's setting) or nothing (whole
plans from BOS). Constrained decoding masks the logits of the whole batch at once so that only
tokens that keep the sequence parsable are possible, and room polygons stay rectilinear (each
edge axis-parallel, including the closing one, an even number of at least 4 vertices) with
every vertex inside or on the prompt's boundary.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from tqdm.auto import tqdm

from . import tokens as tk
from .plan import GRID, FloorPlan

N = GRID


def boundary_grid_mask(boundary: Sequence[tuple[int, int]]) -> np.ndarray:
    """(y, x) grid points inside or on a rectilinear boundary: a point is in when one of the four
    pixels around it has its centre inside."""
    from matplotlib.path import Path as MplPath
    yy, xx = np.mgrid[0:N, 0:N]
    inside = MplPath(np.asarray(boundary, float)).contains_points(
        np.stack([xx.ravel() + 0.5, yy.ravel() + 0.5], 1)).reshape(N, N)     # pixel (row y, col x)
    p = np.pad(inside, ((1, 0), (1, 0)))
    return p[1:, 1:] | p[:-1, 1:] | p[1:, :-1] | p[:-1, :-1]


class RoomConstraint:
    """Per-sequence decoding state after the prompt (which must end with the door) and the mask
    of tokens that keep rooms parsable, rectilinear and inside the boundary."""

    def __init__(self, boundaries: list, device):
        B = len(boundaries)
        self.inside = torch.from_numpy(np.stack([boundary_grid_mask(b) for b in boundaries])).to(device)
        self.col_any = self.inside.any(1)                       # (B, x): some y is inside
        z = lambda: torch.zeros(B, dtype=torch.long, device=device)
        self.n_coord, self.n_v, self.n_rooms = z(), z(), z()    # coords / vertices in this room, rooms
        self.cx, self.px, self.py, self.fx, self.fy = z(), z(), z(), z(), z()
        self.in_room = torch.zeros(B, dtype=torch.bool, device=device)
        self.sx, self.sy = z(), z()                             # direction signs of the last edge
        self.closing = torch.zeros(B, dtype=torch.bool, device=device)
        self.done = torch.zeros(B, dtype=torch.bool, device=device)
        self.ar = torch.arange(B, device=device)
        self.v = torch.arange(N, device=device)

    def allowed(self, remaining: torch.Tensor | None = None, wants_end: torch.Tensor | None = None) -> torch.Tensor:
        """Tokens allowed next; `remaining` = tokens left before max_len (no room is started
        that cannot be finished, and a closable room closes when the budget runs out).
        `wants_end`: where the model would end the room but the polygon cannot close yet, only
        the moves that make it closable next are left (towards the first vertex's x or y)."""
        B = self.ar.shape[0]
        if remaining is None:
            remaining = torch.full((B,), 10 ** 6, device=self.inside.device)
        ok = torch.zeros(B, tk.VOCAB_SIZE, dtype=torch.bool, device=self.inside.device)
        room_types = slice(tk.ROOM_BASE, tk.COORD_BASE)
        coords = slice(tk.COORD_BASE, tk.VOCAB_SIZE)
        pending_y = self.in_room & (self.n_coord % 2 == 1)
        first_x = self.in_room & (self.n_coord == 0)
        after_vertex = self.in_room & (self.n_coord % 2 == 0) & (self.n_v > 0)
        can_close = after_vertex & (self.n_v >= 4) & ((self.px == self.fx) | (self.py == self.fy))
        can_end_segment = (~self.in_room) | can_close
        ok[:, room_types] = (can_end_segment & (remaining >= 10))[:, None]
        ok[:, tk.EOS] = can_end_segment & (self.n_rooms > 0)
        # x of the first vertex: any column with an inside point
        x_first = self.col_any & first_x[:, None]
        # x of a later vertex: same x as before (vertical edge) or a point (x, py) inside (horizontal)
        row_py = self.inside[self.ar, self.py]                                   # (B, x)
        same_raw = self.v[None] == self.px[:, None]
        # a vertical move is only offered where some y can follow it (no dead end)
        col_px = self.inside[self.ar, :, self.px]
        # y values that would double back over the previous vertical edge (a spike)
        back_y = (torch.sign(self.v[None] - self.py[:, None]) == -self.sy[:, None]) & (self.sy != 0)[:, None]
        vertical_ok = (col_px & (self.v[None] != self.py[:, None]) & ~back_y).any(1)
        same = same_raw & vertical_ok[:, None]
        # no spike: a horizontal edge may not double back over the previous horizontal one
        back_x = torch.sign(self.v[None] - self.px[:, None]) == -self.sx[:, None]
        x_next = (same | (row_py & ~same_raw & ~(back_x & (self.sx != 0)[:, None]))) & after_vertex[:, None]
        if wants_end is not None:
            steer = wants_end & after_vertex & ~can_close
            towards = same | (self.v[None] == self.fx[:, None])
            x_next = torch.where(steer[:, None] & (x_next & towards).any(1, keepdim=True), x_next & towards, x_next)
            self.closing = torch.where(after_vertex, steer, self.closing)
        # y: inside at (cx, y); rectilinear: y == py unless x == px, then y must move
        col_cx = self.inside[self.ar, :, self.cx]                                # (B, y)
        same_x = self.cx == self.px
        rect = torch.where((self.n_v == 0)[:, None], torch.ones_like(col_cx),
                           torch.where(same_x[:, None], (self.v[None] != self.py[:, None]) & ~back_y,
                                       self.v[None] == self.py[:, None]))
        y_ok = col_cx & rect & pending_y[:, None]
        to_fy = (self.v[None] == self.fy[:, None]) & (self.closing & same_x)[:, None]
        y_ok = torch.where(to_fy.any(1, keepdim=True) & (y_ok & to_fy).any(1, keepdim=True), y_ok & to_fy, y_ok)
        x_next = x_next & ~(can_close & (remaining < 3))[:, None]   # budget gone: close what can close
        ok[:, coords] = x_first | x_next | y_ok
        stuck = ~ok.any(1) & ~self.done     # nothing fits: end here (reported as unparsable if so)
        ok[stuck, tk.EOS] = True
        ok[self.done] = False
        ok[self.done, tk.PAD] = True
        return ok

    def update(self, tok: torch.Tensor) -> None:
        is_coord = tok >= tk.COORD_BASE
        is_room = (tok >= tk.ROOM_BASE) & (tok < tk.COORD_BASE)
        val = (tok - tk.COORD_BASE).clamp_min(0)
        x_step = is_coord & (self.n_coord % 2 == 0)
        y_step = is_coord & (self.n_coord % 2 == 1)
        self.cx = torch.where(x_step, val, self.cx)
        first = y_step & (self.n_v == 0)
        self.fx = torch.where(first, self.cx, self.fx)
        self.fy = torch.where(first, val, self.fy)
        later = y_step & (self.n_v > 0)
        self.sx = torch.where(later, torch.sign(self.cx - self.px), torch.where(is_room, 0, self.sx))
        self.sy = torch.where(later, torch.sign(val - self.py), torch.where(is_room, 0, self.sy))
        self.px = torch.where(y_step, self.cx, self.px)
        self.py = torch.where(y_step, val, self.py)
        self.n_v = torch.where(y_step, self.n_v + 1, torch.where(is_room, 0, self.n_v))
        self.n_coord = torch.where(is_coord, self.n_coord + 1, torch.where(is_room, 0, self.n_coord))
        self.n_rooms = self.n_rooms + is_room.long()
        self.in_room = self.in_room | is_room
        self.done = self.done | (tok == tk.EOS)


def _sample(logits, temperature, top_p, gen):
    probs = torch.softmax(logits / max(temperature, 1e-6), -1)
    if top_p < 1.0:
        sp, si = probs.sort(-1, descending=True)
        keep = sp.cumsum(-1) - sp < top_p
        sp = torch.where(keep, sp, 0.0)
        probs = torch.zeros_like(probs).scatter(-1, si, sp)
    return torch.multinomial(probs, 1, generator=gen).squeeze(-1)


@torch.no_grad()
def generate_ids(model, prompts: list[list[int]], decoding: str = "greedy", max_len: int = 320,
                 temperature: float = 1.0, top_p: float = 0.9, seed: int = 0,
                 boundaries: list | None = None) -> list[list[int]]:
    """Continue each prompt (token ids) until EOS or max_len; one batch, left-padded."""
    if decoding not in ("greedy", "sample", "constrained"):
        raise ValueError(f"decoding must be greedy, sample or constrained, got {decoding!r}")
    dev = next(model.parameters()).device
    B = len(prompts)
    P = max(map(len, prompts))
    ids = torch.full((B, P), tk.PAD, dtype=torch.long)
    mask = torch.zeros((B, P), dtype=torch.long)
    for i, p in enumerate(prompts):
        ids[i, P - len(p):] = torch.tensor(p)
        mask[i, P - len(p):] = 1
    xy_np, vx_np = tk.indices(ids.numpy())
    xy, vx = torch.from_numpy(xy_np), torch.from_numpy(vx_np)
    ids, mask, xy, vx = ids.to(dev), mask.to(dev), xy.to(dev), vx.to(dev)
    pos = (mask.cumsum(1) - 1).clamp_min(0)
    # coordinates since the last non-coordinate token, per sequence (for the next indices)
    run = torch.tensor([len(p) - 1 - max(i for i, t in enumerate(p) if t < tk.COORD_BASE) for p in prompts], device=dev)
    cons = None
    if decoding == "constrained":
        if boundaries is None or any(p[-5] != tk.DOOR for p in prompts):
            raise ValueError("constrained decoding needs boundary + door prompts (ending with the door)")
        cons = RoomConstraint(boundaries, dev)
    gen = torch.Generator(device=dev).manual_seed(seed)
    out = model(input_ids=ids, xy_ids=xy, vertex_ids=vx, attention_mask=mask, position_ids=pos, use_cache=True)
    cache, logits = out.cache, out.logits[:, -1]
    last_pos = pos[:, -1]
    seqs = [list(p) for p in prompts]
    lengths = torch.tensor([len(p) for p in prompts], device=dev)
    finished = lengths >= max_len
    for step in range(max_len - int(lengths.min())):
        logits = logits.float()
        if cons is not None:
            top = logits.argmax(-1)
            wants_end = (top == tk.EOS) | ((top >= tk.ROOM_BASE) & (top < tk.COORD_BASE))
            logits = logits.masked_fill(~cons.allowed(max_len - lengths, wants_end), float("-inf"))
        tok = logits.argmax(-1) if decoding != "sample" else _sample(logits, temperature, top_p, gen)
        tok = torch.where(finished, torch.full_like(tok, tk.PAD), tok)
        if cons is not None:
            cons.update(tok)
        for i, t in enumerate(tok.tolist()):
            if not finished[i]:
                seqs[i].append(t)
        lengths = lengths + (~finished).long()
        finished = finished | (tok == tk.EOS) | (lengths >= max_len)
        if bool(finished.all()):
            break
        is_coord = tok >= tk.COORD_BASE
        run = torch.where(is_coord, run + 1, 0)
        nxy = torch.where(is_coord, 2 - run % 2, 0)
        nvx = torch.where(is_coord, (run + 1) // 2, 0)
        mask = torch.cat([mask, torch.ones(B, 1, dtype=mask.dtype, device=dev)], 1)
        last_pos = last_pos + 1
        out = model(input_ids=tok[:, None], xy_ids=nxy[:, None], vertex_ids=nvx[:, None], attention_mask=mask,
                    position_ids=last_pos[:, None].clamp_max(model.config.n_positions - 1), cache=cache, use_cache=True)
        # (a finished sequence keeps being fed PAD; its outputs are ignored)
        cache, logits = out.cache, out.logits[:, -1]
    return seqs


def generate(model, prompts: Sequence[FloorPlan] | None = None, n: int = 0, decoding: str = "greedy",
             batch_size: int = 64, progress: bool = True, **kw) -> list[dict]:
    """Plans (DESIGN JSON dicts, with "error" when a sequence does not parse) for each prompt plan
    (its boundary and door), or `n` whole plans from nothing."""
    if prompts is not None:
        items = [(p.id, tk.encode_ids(p, rooms=False, eos=False), list(p.boundary)) for p in prompts]
    else:
        items = [(f"scratch-{i}", [tk.BOS], None) for i in range(n)]
    out = []
    for k in tqdm(range(0, len(items), batch_size), desc=f"generating ({decoding})", disable=not progress):
        chunk = items[k:k + batch_size]
        seqs = generate_ids(model, [c[1] for c in chunk], decoding,
                            boundaries=[c[2] for c in chunk] if prompts is not None else None,
                            seed=kw.pop("seed", 0) + k, **kw)
        out += [tk.try_decode(s, pid) for (pid, _, _), s in zip(chunk, seqs)]
    return out


def write_generated(path: str | Path, records: list[dict]) -> Path:
    from .plan import write_jsonl
    return write_jsonl(path, records)
