"""The decoder by hand: a state, its memo and the last step's masks behind the small interface
that tests, explanations and the studio step with (`allowed`, then `update` with a token)."""
from __future__ import annotations

from types import SimpleNamespace

import torch

from ..core import tokens as tk
from . import backtrack, stages
from .config import DecoderConfig
from .masks import StepMasks, between_rooms, step_masks
from .rules.capacity import Memo
from .state import DecodeState


class PlanState:
    """B plans after their prompt. `allowed(remaining)` gives (next-token mask, stuck rows),
    `update(tok)` advances by the chosen tokens; a stuck row is rolled back with `rollback`.
    Decoder settings as keywords (`DecoderConfig`'s fields) or as `config`."""

    def __init__(self, boundaries: list, device, sizes=None, config: DecoderConfig | None = None,
                 kept: list | None = None, doors: list | None = None, **settings):
        self.config = (config or DecoderConfig()).replace(**settings, **({"sizes": sizes} if sizes else {}))
        self.state = DecodeState.start(boundaries, self.config, device, kept, doors=doors)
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

    def rewind(self, r: int, rooms: int) -> None:
        """Row r back to before its last `rooms` rooms (the one being written counts)."""
        backtrack.rewind(self.state, self.memo, self._step(), r, rooms)

    def give_back(self, rows: torch.Tensor):
        return backtrack.give_back(self.state, self.memo, self._step(), rows)

    def view(self, tok: torch.Tensor | None = None, logits: torch.Tensor | None = None,
             remaining: torch.Tensor | None = None, written=None) -> stages.View:
        """What a stage sees of these plans, at this step (`allowed` called first); `written(r)`:
        the tokens of each room in row r's sequence (None: these plans keep no sequences)."""
        logits = torch.zeros(self.state.B, tk.VOCAB_SIZE) if logits is None else logits
        rows = SimpleNamespace(state=self.state, memo=self.memo, rooms_written=written,
                               iterations_left=lambda: remaining)
        return stages.View(rows, logits, lambda: remaining, self._step(), tok)

    def run_stage(self, stage, view: stages.View) -> list:
        """One stage on `view`, its instructions applied (a rewind: the state's side; these
        plans keep no sequences). Returns the instructions."""
        instructions = stage(view)
        for ins in instructions:
            if stages.apply_to_state(ins, view):
                continue
            if not isinstance(ins, stages.Rewind):
                raise TypeError(f"the stepper applies no {type(ins).__name__}")
            for r, d in ins.rooms.items():
                backtrack.rewind(self.state, self.memo, view.step, r, d)
            if ins.then is not None:
                ins.then.apply(self.state, self.memo)
        return instructions

    def force_rooms(self) -> None:
        """The tiling rules' forced tokens on this step's masks (`stages.forced_rooms`)."""
        self.run_stage(stages.forced_rooms, self.view())

    def last_rooms(self, tok: torch.Tensor, logits: torch.Tensor, remaining: torch.Tensor,
                   late: torch.Tensor | None = None, lacking: bool = True) -> torch.Tensor:
        """`tok` with the last region taken as a last room (`stages.last_rooms`; `lacking`
        False: `stages.last_rooms_clean`); `late`: the rows in their last iterations."""
        view = self.view(tok, logits, remaining)
        view.late = late
        self.run_stage(stages.last_rooms if lacking else stages.last_rooms_clean, view)
        return view.tok

    def grow_rooms(self, tok: torch.Tensor, remaining: torch.Tensor, written=None) -> dict:
        """Rooms grown into their leftovers (`stages.grow`): {row: (its next token, rooms it
        went back)}."""
        out = self.run_stage(stages.grow, self.view(tok, None, remaining, written))
        if not out:
            return {}
        rewind, force = out
        return {r: (force.tokens[r][0], d) for r, d in rewind.rooms.items()}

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
