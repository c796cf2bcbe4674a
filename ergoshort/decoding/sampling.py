"""Choosing a token from (masked) logits: the argmax, or a draw at a temperature with top-p."""
from __future__ import annotations

import torch


def sample(logits: torch.Tensor, temperature: float, top_p: float, gen: torch.Generator) -> torch.Tensor:
    """One token per row from softmax(logits / temperature), restricted to the smallest set of
    tokens whose probability reaches top_p. Masked entries are -inf and never drawn."""
    probs = torch.softmax(logits / max(temperature, 1e-6), -1)
    if top_p < 1.0:
        sp, si = probs.sort(-1, descending=True)
        keep = sp.cumsum(-1) - sp < top_p
        sp = torch.where(keep, sp, 0.0)
        probs = torch.zeros_like(probs).scatter(-1, si, sp)
    return torch.multinomial(probs, 1, generator=gen).squeeze(-1)


def choose(logits: torch.Tensor, sampled: bool, temperature: float, top_p: float, gen: torch.Generator) -> torch.Tensor:
    return sample(logits, temperature, top_p, gen) if sampled else logits.argmax(-1)
