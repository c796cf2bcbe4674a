"""Choosing a token from (masked) logits: the argmax, or a draw at a temperature with top-p.

A draw's randomness is a function of its own key (the seed and the draw's place in the run)
and a counter (the row's iteration), not of a generator shared by the batch: a plan does not
depend on which other plans share its batch, how wide the batch is, when its row was refilled,
or which prompts a resumed run skips.

>>> k = draw_keys(7, torch.tensor([0, 1, 2]))
>>> u = uniform(k, torch.tensor([5, 5, 5]))
>>> bool(((u >= 0) & (u < 1)).all()), torch.equal(u, uniform(k, torch.tensor([5, 5, 5])))
(True, True)
>>> len(set(u.tolist()))
3
"""
from __future__ import annotations

import torch

# raised whenever the sampler changes which token a given key, counter and distribution give,
# so that cached sampled generations made by another sampler are not reused
SAMPLER_VERSION = 2
_M32 = 0xFFFFFFFF


def _mix(x: torch.Tensor) -> torch.Tensor:
    """A 32-bit integer hash (the "lowbias32" finaliser), on int64 tensors holding 32-bit values;
    products wrap in 64 bits, and their low 32 bits are what the hash keeps."""
    x = x & _M32
    x = (x ^ (x >> 16)) * 0x7FEB352D & _M32
    x = (x ^ (x >> 15)) * 0x846CA68B & _M32
    return x ^ (x >> 16)


def draw_keys(seed: int, index: torch.Tensor) -> torch.Tensor:
    """(n,) the key of each draw from the run's seed and the draws' places `index` (n,)."""
    return _mix(_mix(torch.full_like(index, int(seed) & _M32)) ^ _mix(index + 0x9E3779B9))


def uniform(keys: torch.Tensor, counter: torch.Tensor) -> torch.Tensor:
    """(n,) float64 in [0, 1): one number per draw key and counter (53 bits from two hashes)."""
    hi = _mix(keys ^ _mix(2 * counter))
    lo = _mix(keys ^ _mix(2 * counter + 1))
    return ((hi >> 6).double() * 2.0 ** 27 + (lo >> 5).double()) / 2.0 ** 53


def sample(logits: torch.Tensor, temperature: float, top_p: float, u: torch.Tensor) -> torch.Tensor:
    """One token per row from softmax(logits / temperature), restricted to the smallest set of
    tokens whose probability reaches top_p, by inverting its distribution at `u` (n,) in [0, 1).
    Masked entries are -inf and never drawn."""
    probs = torch.softmax(logits.double() / max(temperature, 1e-6), -1)
    sp, si = probs.sort(-1, descending=True)
    if top_p < 1.0:
        sp = torch.where(sp.cumsum(-1) - sp < top_p, sp, 0.0)
    cdf = sp.cumsum(-1)
    at = torch.searchsorted(cdf, (u * cdf[:, -1])[:, None], right=True).clamp_max(sp.shape[1] - 1)
    # past the last token of positive probability (rounding in the sum): that token
    at = torch.minimum(at, ((sp > 0).sum(-1, keepdim=True) - 1).clamp_min(0))
    return si.gather(1, at).squeeze(1)


def choose(logits: torch.Tensor, sampled: bool, temperature: float, top_p: float,
           u: torch.Tensor | None = None) -> torch.Tensor:
    return sample(logits, temperature, top_p, u) if sampled else logits.argmax(-1)
