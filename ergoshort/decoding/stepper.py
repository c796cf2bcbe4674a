"""The decoder by hand: a state, its memo and the last step's masks behind the small interface
that tests, explanations and the studio step with (`allowed`, then `update` with a token)."""
from __future__ import annotations

import torch

from . import backtrack
from .config import DecoderConfig
from .masks import StepMasks, between_rooms, step_masks
from .rules.capacity import Memo
from .state import DecodeState


class PlanState:
    """B plans after their prompt. `allowed(remaining)` gives (next-token mask, stuck rows),
    `update(tok)` advances by the chosen tokens; a stuck row is rolled back with `rollback`.
    Decoder settings as keywords (`DecoderConfig`'s fields) or as `config`."""

    def __init__(self, boundaries: list, device, sizes=None, config: DecoderConfig | None = None,
                 kept: list | None = None, **settings):
        self.config = (config or DecoderConfig()).replace(**settings, **({"sizes": sizes} if sizes else {}))
        self.state = DecodeState.start(boundaries, self.config, device, kept)
        self.memo = Memo()
        self.step: StepMasks | None = None

    def _step(self) -> StepMasks:
        if self.step is None:
            B, dev = self.state.B, self.state.free.device
            self.step = StepMasks(torch.zeros(B, 1, dtype=torch.bool, device=dev),
                                  torch.zeros(B, dtype=torch.bool, device=dev),
                                  torch.zeros(B, dtype=torch.bool, device=dev), {})
        return self.step

    def allowed(self, remaining: torch.Tensor, top: torch.Tensor | None = None):
        self.step = step_masks(self.state, self.memo, remaining, top)
        return self.step.ok, self.step.stuck

    def update(self, tok: torch.Tensor) -> None:
        backtrack.advance_rows(self.state, self.memo, self._step(), tok)

    def rollback(self, rows: torch.Tensor) -> torch.Tensor:
        return backtrack.rollback(self.state, self.memo, self._step(), rows)

    def give_back(self, rows: torch.Tensor):
        return backtrack.give_back(self.state, self.memo, self._step(), rows)

    def score(self, r: int) -> tuple[int, int]:
        return backtrack.score(self.state, self._step(), r)

    def between_rooms(self, rows: torch.Tensor, remaining: torch.Tensor, top: torch.Tensor | None = None) -> torch.Tensor:
        return between_rooms(self.state, self.memo, rows, remaining, top)

    @property
    def closable(self) -> torch.Tensor:
        return self._step().closable

    def __getattr__(self, name):
        # the state's fields read through: `free`, `path` fields (`in_room`, `visited`, ...) and
        # the retry memory's (`forbidden`, `retries_left`, ...)
        state = self.__dict__.get("state")
        for part in (state, getattr(state, "path", None), getattr(state, "retry", None)):
            if part is not None and name in getattr(part, "__dataclass_fields__", {}):
                return getattr(part, name)
        raise AttributeError(name)
