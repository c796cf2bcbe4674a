"""The constrained decoder's rules as stages, applied in one declared order (`STAGES`).

A stage is a callable taking a `View` of the rows in flight and returning a list of
instructions; it writes nothing. The loop (`loop.Decoder.choose`) applies each stage's
instructions before it calls the next, and is the only place that applies them:

    Masks(step)                 this step's allowed tokens, from the rules
    Allow(rows, ok)             the allowed tokens of `rows` replaced by `ok` (n, V)
    Stuck(rows, drop_forced)    `rows` cannot go on where they stand (Unstuck: they can)
    Late(rows)                  rows in their last iterations: no more retries
    Draw()                      the sampler chooses every row's token from its masks
    Force(tokens)               {row: tokens}: the first replaces the chosen token, the rest
                                are forced in the steps that follow
    Rewind(rooms, then, after)  {row: rooms back}; `then` (what the retry policy keeps of
                                it, e.g. the start to forbid) is written once they went back;
                                `after`: "mask" works out their masks again, "draw" also
                                draws again; `keep`: rows whose plan, as it would end now, is
                                kept first

A new rule is a new small module of its family and one line in `STAGES` (docs/decoding.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol

import torch

from ..core import tokens as tk
from . import backtrack
from .masks import StepMasks, step_masks
from .rules import access as access_rule
from .rules import front_door as front_door_rule
from .state import CLOSE_LAST


@dataclass(frozen=True)
class Masks:
    step: StepMasks


@dataclass(frozen=True)
class Allow:
    rows: torch.Tensor
    ok: torch.Tensor


@dataclass(frozen=True)
class Stuck:
    rows: list
    drop_forced: bool = False


@dataclass(frozen=True)
class Unstuck:
    rows: torch.Tensor


@dataclass(frozen=True)
class Late:
    rows: torch.Tensor


@dataclass(frozen=True)
class Draw:
    pass


@dataclass(frozen=True)
class Force:
    tokens: dict


@dataclass(frozen=True)
class Rewind:
    rooms: dict
    then: object | None = None      # has `apply(state, memo)`
    after: str | None = None        # None, "mask" or "draw"
    keep: list = field(default_factory=list)


@dataclass
class View:
    """What a stage reads (and must not write): the rows in flight (`rows.state`, their
    sequences), this iteration's logits, masks and chosen tokens so far, and each row's tokens
    left (`left()`)."""
    rows: object
    logits: torch.Tensor
    left: Callable[[], torch.Tensor]
    step: StepMasks | None = None
    tok: torch.Tensor | None = None
    late: torch.Tensor | None = None
    rewound: list = field(default_factory=list)

    @property
    def state(self):
        return self.rows.state

    @property
    def config(self):
        return self.rows.state.tables.config


class Stage(Protocol):
    def __call__(self, view: View) -> list: ...


def wind_down(v: View) -> list:
    """Rows down to their last iterations stop retrying (`backtrack.late_rows`)."""
    return [Late(backtrack.late_rows(v.state, v.rows.iterations_left()))]


def rule_masks(v: View) -> list:
    """Every row's allowed tokens, from the rules (`masks.step_masks`)."""
    return [Masks(step_masks(v.state, v.rows.memo, v.left(), v.logits.argmax(-1)))]


def forced_rooms(v: View) -> list:
    """Rows writing the tiling rules' rooms take their next forced token; where the outline
    ends, the room closes; where it cannot close there, the row is stuck."""
    f = backtrack.forced_tokens(v.state, v.step)
    out = []
    if f.stuck:
        out.append(Stuck(f.stuck, drop_forced=True))
    if f.close:
        rows = torch.tensor(f.close, device=v.logits.device)
        ok = v.step.ok[rows].clone()
        ok[:, tk.COORD_BASE:] = False
        out.append(Allow(rows, ok))
    if f.only:
        rows = torch.tensor(list(f.only), device=v.logits.device)
        ok = torch.zeros(len(rows), tk.VOCAB_SIZE, dtype=torch.bool, device=v.logits.device)
        ok[torch.arange(len(rows)), torch.tensor(list(f.only.values()))] = True
        out += [Allow(rows, ok), Unstuck(rows)]
    return out


def stuck_rows(v: View) -> list:
    """Stuck rows in a room drop it and stand between rooms, their start forbidden
    (`backtrack.RolledBack`)."""
    if not bool(v.step.stuck.any()):
        return []
    rows = v.step.stuck.nonzero().squeeze(1)
    in_room = rows[v.state.path.in_room[rows]]
    if in_room.numel() == 0:
        return []
    return [Rewind({r: 1 for r in in_room.tolist()}, backtrack.RolledBack.of(v.state, in_room), "mask")]


def end_stuck(v: View) -> list:
    """A stuck row that stood between rooms, is out of retries or has nothing allowed after
    its rollback ends its plan here."""
    if not bool(v.step.stuck.any()):
        return []
    rows = v.step.stuck.nonzero().squeeze(1)
    went_back = torch.zeros(len(rows), dtype=torch.bool, device=rows.device)
    if v.rewound:
        went_back = torch.isin(rows, torch.tensor(v.rewound, device=rows.device))
    give_up = ~went_back | ~backtrack.may_go_on(v.state, rows) | ~v.step.ok[rows].any(1)
    rows = rows[give_up]
    if rows.numel() == 0:
        return []
    ok = torch.zeros(len(rows), tk.VOCAB_SIZE, dtype=torch.bool, device=rows.device)
    ok[:, tk.EOS] = True
    return [Allow(rows, ok)]


def sample(v: View) -> list:
    return [Draw()]


def grow(v: View) -> list:
    """Rows whose room would close leaving leftovers no room can take write it again, grown
    into them, or a room before it does (`backtrack.grown_rooms`)."""
    grown = backtrack.grown_rooms(v.state, v.step, v.tok, v.left(), v.rows.rooms_written)
    if not grown:
        return []
    return [Rewind({r: rooms for r, (rooms, _) in grown.items()}, backtrack.Regrown(list(grown))),
            Force({r: tokens for r, (_, tokens) in grown.items()})]


def front_door(v: View) -> list:
    """A room that would be the front door's room, of a type the door may not open into, is
    written again as a circulation room, or rolled back where none fits (`rules/front_door.py`)."""
    return _written_again(v, *front_door_rule.door_rooms(v.state, v.step, v.tok, v.rows.rooms_written))


def access(v: View) -> list:
    """A closing room that leaves a bedroom, kitchen or bathroom with no way into circulation
    is written again as a circulation room, or rolled back where none fits (`rules/access.py`)."""
    return _written_again(v, *access_rule.access_rooms(v.state, v.step, v.tok, v.rows.rooms_written, set(v.rewound)))


def _written_again(v: View, again: dict, back: list) -> list:
    """Closing rooms written again as they are told ({row: tokens}), or rolled back (`back`)."""
    out = []
    if again:
        out += [Rewind({r: 1 for r in again}, backtrack.Regrown(list(again))), Force(again)]
    if back:
        rows = torch.tensor(back, device=v.logits.device)
        out.append(Rewind({r: 1 for r in back}, backtrack.RolledBack.of(v.state, rows), "draw"))
    return out


def last_rooms_clean(v: View) -> list:
    """The last region as a last room, where the plan lacks nothing and it has no narrow space
    (before the give-back, which lets the model write the others)."""
    return _last_rooms(v, lacking=False)


def last_rooms(v: View) -> list:
    """The last region as a last room (`backtrack.last_rooms`)."""
    return _last_rooms(v, lacking=True)


def _last_rooms(v: View, lacking: bool) -> list:
    found = backtrack.last_rooms(v.state, v.step, v.tok, v.logits, v.left(), v.late, lacking=lacking)
    return [Force(found)] if found else []


def give_back(v: View) -> list:
    """Rows whose plan would end (EOS) lacking a required or an always-there room give rooms
    back and choose again (`backtrack.GivenBack`); a plan as it would have ended is kept where
    it is the row's best so far."""
    if not v.config.backtrack:
        return []
    ending = (v.tok == tk.EOS).nonzero().squeeze(1).tolist()
    ending = [r for r in ending if v.state.retry.forced[r][:1] != [CLOSE_LAST]]   # a last region ends as written
    if not ending:
        return []
    note = backtrack.GivenBack.of(v.state, v.step, ending)
    keep = [r for r, best in zip(note.rows, note.best) if best]
    if not note.rows:
        return []
    return [Rewind(dict(zip(note.rows, note.depth)), note, "draw", keep)]


def apply_to_state(ins, view: View) -> bool:
    """Apply an instruction that edits this step's masks, the chosen tokens or the retry policy
    (the loop and the stepper share this); False for the others (`Draw`, `Rewind`: theirs)."""
    st, state = view.step, view.state
    if isinstance(ins, Masks):
        view.step = ins.step
    elif isinstance(ins, Allow):
        st.ok[ins.rows] = ins.ok
    elif isinstance(ins, Stuck):
        st.stuck[ins.rows] = True
        for r in ins.rows if ins.drop_forced else ():
            state.retry.forced[r].clear()
    elif isinstance(ins, Unstuck):
        st.stuck[ins.rows] = False
    elif isinstance(ins, Late):
        backtrack.wind_down(state, ins.rows)
        view.late = ins.rows
    elif isinstance(ins, Force):
        view.tok = view.tok.clone()
        for r, tokens in ins.tokens.items():
            view.tok[r] = tokens[0]
            state.retry.forced[r] = tokens
    else:
        return False
    return True


# The order the loop applies them in, each on what the ones before it left.
STAGES: tuple[Stage, ...] = (
    wind_down,
    rule_masks,
    forced_rooms,
    stuck_rows,
    end_stuck,
    sample,
    front_door,
    access,
    grow,
    last_rooms_clean,
    give_back,
    last_rooms,
)
