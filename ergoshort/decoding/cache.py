"""The model's side of decoding: prompts into a batch, and a KV cache whose rows are written at a
column of their own, so that a row that rolls back writes its retry over what it dropped and a
finished row takes up a new prompt in place. This module and `loop.py` are the only code that
calls the model.
"""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from ..core import tokens as tk


def left_padded(prompts: list[list[int]], dev):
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


class RowCache:
    """Keys and values of B sequences in preallocated columns, each row's from its first column
    (prompts unpadded) and its next token at the column of its length, so that a rolled-back row
    writes over the room it dropped: the cache never grows, and attention spans only the
    columns in use. A stand-in for the library's cache with the one method GPT-2's attention
    calls (`update`).

    Attention reads every column up to the widest row's, so rows of very different lengths waste
    most of its work on masked columns. Rows are therefore stored by length, longest first (row r
    of the batch lives in storage row `phys[r]`; re-sorted after new prompts come in, the one time
    the lengths scatter), and `attend` runs in `BLOCKS` groups of storage rows, each over its own
    widest row's columns. Each row's arithmetic is the same whatever its group."""

    BLOCKS = 4

    def __init__(self, prefill, start: torch.Tensor, width: int):
        """`width`: the most tokens a row may hold (its prompt's, if longer)."""
        layers = [(layer.keys, layer.values) for layer in prefill.layers]
        B, H, P, D = layers[0][0].shape
        width = max(width, P)
        self.keys = [k.new_zeros(B, H, width, D) for k, _ in layers]
        self.values = [v.new_zeros(B, H, width, D) for _, v in layers]
        for l, (k, v) in enumerate(layers):
            self.keys[l][:, :, :P], self.values[l][:, :, :P] = _unpadded(k, start), _unpadded(v, start)
        self._stored_as(torch.arange(B, device=start.device))
        self.col = torch.zeros_like(start)
        self.used, self.unsorted = P, False

    def refill(self, rows: torch.Tensor, prefill, start: torch.Tensor) -> None:
        """Rows that take up new prompts: their prompts' keys and values (a prefill of just
        those prompts, left-padded from column `start`) in the first columns."""
        at = self.phys[rows]
        for l, layer in enumerate(prefill.layers):
            P = layer.keys.shape[2]
            self.keys[l][at, :, :P] = _unpadded(layer.keys, start)
            self.values[l][at, :, :P] = _unpadded(layer.values, start)
        self.unsorted = True

    def keep_rows(self, rows: torch.Tensor) -> None:
        """Only `rows` stay, in their order (copies each layer's keys and values once)."""
        at = self.phys[rows]
        self.keys = [k[at] for k in self.keys]
        self.values = [v[at] for v in self.values]
        self.col = self.col[rows]
        self._stored_as(torch.arange(len(rows), device=rows.device))
        self.unsorted = True

    def point(self, length: torch.Tensor) -> torch.Tensor:
        """Before a step: each row's next token goes to column length - 1. Returns the 4-D
        attention mask (B, 1, 1, columns in use) of the columns each row may see."""
        self.col = length - 1
        self.used = int(self.col.max()) + 1
        if self.unsorted:
            self._sort()
        _, H, W, _ = self.keys[0].shape
        # the rows of a (B * H * W, D) view that the new keys and values go to, one per head
        self.slots = ((self.phys[:, None] * H + torch.arange(H, device=self.col.device)[None]) * W
                      + self.col[:, None]).reshape(-1)
        mask = (torch.arange(self.used, device=self.col.device)[None] <= self.col[:, None])[:, None, None]
        self._blocks(mask)
        return mask

    def _sort(self) -> None:
        """Storage rows re-ordered by column, widest first (copies the columns in use once)."""
        order = torch.argsort(self.col, descending=True, stable=True)      # batch rows, widest first
        at, used = self.phys[order], self.used
        for l in range(len(self.keys)):
            self.keys[l][:, :, :used] = self.keys[l][at, :, :used]
            self.values[l][:, :, :used] = self.values[l][at, :, :used]
        phys = torch.empty_like(self.phys)
        phys[order] = torch.arange(len(order), device=order.device)
        self._stored_as(phys)
        self.unsorted = False

    def _stored_as(self, phys: torch.Tensor) -> None:
        """Batch row r lives in storage row phys[r] (and storage row j holds batch row
        `by_storage[j]`)."""
        self.phys, self.by_storage = phys, torch.argsort(phys)
        self.in_order = bool((phys == torch.arange(len(phys), device=phys.device)).all())

    def _blocks(self, mask: torch.Tensor) -> None:
        """The groups `attend` runs: (storage rows, batch rows in them, their mask), each over
        the columns of its widest row; one group where the widths would not differ, and none
        (attention over the batch as stored, under `mask`) where storage is also in batch order."""
        B, rows = len(self.col), self.by_storage
        n = max(1, min(self.BLOCKS, B // 8))
        bounds = [B * i // n for i in range(n + 1)]
        cols = self.col[rows]
        widths = [int(cols[a:b].max()) + 1 for a, b in zip(bounds, bounds[1:])]
        if len(set(widths)) == 1:
            if self.in_order:
                self.groups, self.additive = None, _additive(mask, self.keys[0].dtype)
                return
            # one group still reads storage in place: gathering the rows into batch order
            # would copy every key and value in use, at each layer
            bounds, widths = [0, B], [self.used]
        self.groups = [(slice(a, b), rows[a:b], _additive(mask[rows[a:b], ..., :w], self.keys[0].dtype), w)
                       for (a, b), w in zip(zip(bounds, bounds[1:]), widths)]

    def write(self, key_states, value_states, layer_idx) -> None:
        """The step's keys and values (B, H, 1, D) into each row's column."""
        k, v = self.keys[layer_idx], self.values[layer_idx]
        D = k.shape[3]
        k.view(-1, D).index_copy_(0, self.slots, key_states[:, :, 0].reshape(-1, D))
        v.view(-1, D).index_copy_(0, self.slots, value_states[:, :, 0].reshape(-1, D))

    def update(self, key_states, value_states, layer_idx, *args, **kw):
        """The library's call: write, then every row's keys and values in batch order."""
        self.write(key_states, value_states, layer_idx)
        return self._in_batch_order(layer_idx)

    def _in_batch_order(self, layer_idx: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Layer `layer_idx`'s keys and values of the columns in use, row r of the batch at r
        (a view where storage is in batch order, else a copy)."""
        k, v = self.keys[layer_idx], self.values[layer_idx]
        if self.in_order:
            return k[:, :, :self.used], v[:, :, :self.used]
        return k[self.phys, :, :self.used], v[self.phys, :, :self.used]

    def attend(self, q: torch.Tensor, layer_idx: int, scale: float) -> torch.Tensor:
        """Attention of the step's queries q (B, H, 1, D) over each row's columns in `layer_idx`
        (after `write` put the step's keys and values in), as `point` masked them."""
        if self.groups is None:
            return F.scaled_dot_product_attention(q, *self._in_batch_order(layer_idx), attn_mask=self.additive,
                                                  scale=scale)
        k, v = self.keys[layer_idx], self.values[layer_idx]
        out = torch.empty_like(q)
        for at, r, m, w in self.groups:
            out[r] = F.scaled_dot_product_attention(q[r], k[at, :, :w], v[at, :, :w], attn_mask=m, scale=scale)
        return out


def _additive(mask: torch.Tensor, dtype) -> torch.Tensor:
    """A boolean attention mask as the additive one (0 or -inf) that attention would make of it
    at every call: made once a step, it is shared by the layers (the same arithmetic)."""
    return torch.zeros(mask.shape, dtype=dtype, device=mask.device).masked_fill_(~mask, float("-inf"))


def _unpadded(kv: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Keys or values (B, H, P, D) of left-padded prompts, each row's moved to its first columns
    (what follows its prompt is not read), so that a row's columns in use are its length."""
    B, H, P, D = kv.shape
    idx = (torch.arange(P, device=kv.device)[None] + start[:, None]).clamp_max(P - 1)
    return kv.gather(2, idx[:, None, :, None].expand(B, H, P, D))


def step(model, tok, run, mask, pos, cache):
    """One token per row through the model; (cache, next-token logits). GPT-2 with the sdpa
    attention (the library's default) runs in `_gpt2_step`, the same operations in the same
    order without the library's per-call work, which at these sizes costs more than the
    arithmetic; any other model, through its own forward."""
    nxy, nvx = tk.next_indices(run)
    pos = pos[:, None].clamp_max(model.config.n_positions - 1)
    if _plain_gpt2(model):
        return cache, _gpt2_step(model, tok[:, None], nxy[:, None], nvx[:, None], pos, cache)
    out = model(input_ids=tok[:, None], xy_ids=nxy[:, None], vertex_ids=nvx[:, None], attention_mask=mask,
                position_ids=pos, cache=cache, use_cache=True)
    return out.cache, out.logits[:, -1]


def _plain_gpt2(model) -> bool:
    c = model.config
    return (hasattr(model, "embed") and not model.training and c._attn_implementation == "sdpa"
            and c.activation_function == "gelu_new" and not c.add_cross_attention
            and not getattr(c, "scale_attn_by_inverse_layer_idx", False))


def _gpt2_step(model, ids, xy, vertex, pos, cache) -> torch.Tensor:
    """GPT-2's forward for one new token per row (`transformers`' GPT2Block, unrolled), with
    the keys and values written through `cache.update`."""
    tr = model.transformer
    h = model.embed(ids, xy, vertex) + tr.wpe(pos)
    B, _, C = h.shape
    for i, blk in enumerate(tr.h):
        a = blk.attn
        x = F.layer_norm(h, (C,), blk.ln_1.weight, blk.ln_1.bias, blk.ln_1.eps)
        q, k, v = torch.addmm(a.c_attn.bias, x.view(B, C), a.c_attn.weight).view(B, 1, 3 * C).split(C, dim=2)
        heads = (B, 1, a.num_heads, a.head_dim)
        cache.write(k.view(heads).transpose(1, 2), v.view(heads).transpose(1, 2), i)
        o = cache.attend(q.view(heads).transpose(1, 2), i, a.scaling)
        h = torch.addmm(a.c_proj.bias, o.transpose(1, 2).reshape(B, C), a.c_proj.weight).view(B, 1, C) + h
        x = F.layer_norm(h, (C,), blk.ln_2.weight, blk.ln_2.bias, blk.ln_2.eps)
        m = torch.addmm(blk.mlp.c_fc.bias, x.view(B, C), blk.mlp.c_fc.weight)
        m = 0.5 * m * (1.0 + torch.tanh(math.sqrt(2.0 / math.pi) * (m + 0.044715 * torch.pow(m, 3.0))))   # gelu_new
        h = torch.addmm(blk.mlp.c_proj.bias, m, blk.mlp.c_proj.weight).view(B, 1, C) + h
    h = F.layer_norm(h, (C,), tr.ln_f.weight, tr.ln_f.bias, tr.ln_f.eps)
    return F.linear(h[:, -1], model.lm_head.weight)
