"""Programme rules (`ergoshort.knowledge.programme.Programme`: per type at least / at most / exactly N).

A type that is used up is masked; while a minimum is unmet and its type fits, only the missing
types may start. (That a closing room leaves a place for the missing ones is the closing rule's
`leaves_room_for_missing`.)
"""
from __future__ import annotations

import torch

from ..state import Tables


def programme_types(tables: Tables, counts: torch.Tensor, fits: torch.Tensor) -> torch.Tensor:
    """(n, types): of the types that fit, those the programme allows next, given the room
    counts (n, types) the plan will have."""
    fits = fits & (counts < tables.prog_max[None])
    if tables.has_minimum:
        missing = (counts < tables.prog_min[None]) & fits
        fits &= missing | ~missing.any(1, keepdim=True)
    return fits
