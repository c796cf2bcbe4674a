"""A room programme: how many rooms of each type a plan must have (at least, at most, exactly),
written `bathroom=2,second>=2,balcony<=1`. A domain concept of its own: the constrained decoder
enforces one (`ergoshort.decoding.rules.programme`), best of N and the CLI select and report by it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..core.errors import UserError
from ..core.plan import RoomType


MAX_COUNT = 20       # rooms of one type: more than any apartment of the data holds in all


class ProgrammeError(UserError, ValueError):
    """A programme string that does not parse; the message names the bad part."""


@dataclass(frozen=True)
class Programme:
    """How many rooms of each type a plan must have: per type a minimum and a maximum (None for
    no limit). Written as `bathroom=2,second>=2,balcony<=1` with the names of `RoomType` in lower
    case (living, master, kitchen, bathroom, dining, child, study, second, guest, balcony,
    entrance, storage, wall_in).

    >>> p = Programme.parse("bathroom=2, second>=2,balcony<=1")
    >>> p.minimum[RoomType.BATHROOM], p.maximum[RoomType.BATHROOM], p.minimum[RoomType.SECOND], p.maximum[RoomType.BALCONY]
    (2, 2, 2, 1)
    >>> str(p)
    'bathroom=2,second>=2,balcony<=1'
    >>> Programme.parse("bathroom=two")
    Traceback (most recent call last):
    ...
    ergoshort.knowledge.programme.ProgrammeError: programme part 'bathroom=two': the count must be a whole number 0 or more
    """
    minimum: tuple[int, ...] = (0,) * len(RoomType)
    maximum: tuple[int | None, ...] = (None,) * len(RoomType)

    NAMES = {t.name.lower(): t for t in RoomType}

    def named(self) -> tuple[bool, ...]:
        """Per type: does this programme say how many (a minimum or a maximum)?"""
        return tuple(lo > 0 or hi is not None for lo, hi in zip(self.minimum, self.maximum))

    @classmethod
    def parse(cls, text: str | None) -> "Programme":
        lo, hi = [0] * len(RoomType), [None] * len(RoomType)
        given: dict[tuple[str, str], str] = {}
        for part in (p.strip() for p in (text or "").split(",")):
            if not part:
                continue
            m = re.fullmatch(r"([a-z_ ]+?)\s*(>=|<=|=)\s*(\S+)", part.lower())
            if not m:
                raise ProgrammeError(f"programme part {part!r}: write type=N, type>=N or type<=N")
            name, op, count = m.group(1).strip().replace(" ", "_"), m.group(2), m.group(3)
            if name not in cls.NAMES:
                raise ProgrammeError(f"programme part {part!r}: unknown room type {name!r}; "
                                     f"types: {', '.join(cls.NAMES)}")
            if not count.isdigit():
                raise ProgrammeError(f"programme part {part!r}: the count must be a whole number 0 or more")
            if len(count) > 3 or int(count) > MAX_COUNT:
                raise ProgrammeError(f"programme part {part!r}: at most {MAX_COUNT} rooms of a type")
            for bound in {"=": ("<=", ">="), ">=": (">=",), "<=": ("<=",)}[op]:
                if (name, bound) in given:
                    raise ProgrammeError(f"programme part {part!r}: {name} is already given by "
                                         f"{given[(name, bound)]!r}; give each type once")
                given[(name, bound)] = part
            t, n = cls.NAMES[name], int(count)
            if op in ("=", ">="):
                lo[t] = n
            if op in ("=", "<="):
                hi[t] = n
            if hi[t] is not None and lo[t] > hi[t]:
                raise ProgrammeError(f"programme part {part!r}: at least {lo[t]} and at most {hi[t]} {name} "
                                     "cannot both hold")
        return cls(tuple(lo), tuple(hi))

    def __str__(self) -> str:
        out = []
        for t in RoomType:
            lo, hi = self.minimum[t], self.maximum[t]
            name = t.name.lower()
            if hi is not None and lo == hi:
                out.append(f"{name}={lo}")
            else:
                if lo:
                    out.append(f"{name}>={lo}")
                if hi is not None:
                    out.append(f"{name}<={hi}")
        return ",".join(out)

    def __bool__(self) -> bool:
        return any(self.minimum) or any(h is not None for h in self.maximum)

    def cannot_fit(self, free_cells: float, tokens_left: int, min_area, room_tokens: int) -> str:
        """Why no plan can meet the programme where `free_cells` grid cells are free and
        `tokens_left` tokens of context are left ("" when one may): its minimum rooms, each at
        least its type's smallest plausible area (`min_area`, cells) and `room_tokens` tokens
        (a rectangle's), must fit both. Found before decoding, where a draw would take seconds
        to end short.

        >>> Programme.parse("bathroom=20").cannot_fit(5000, 300, [400] * 13, 9)
        'its rooms need at least 8000 grid cells (39.6 m²), the outline has 5000 (24.7 m²)'
        """
        from ..core.plan import METRES_PER_UNIT
        need = sum(lo * min_area[t] for t, lo in enumerate(self.minimum))
        m2 = METRES_PER_UNIT ** 2
        if need > free_cells:
            return (f"its rooms need at least {need} grid cells ({need * m2:.1f} m²), the outline has "
                    f"{free_cells:.0f} ({free_cells * m2:.1f} m²)")
        rooms = sum(self.minimum)
        if rooms * room_tokens + 1 > tokens_left:
            return f"its {rooms} rooms need {rooms * room_tokens + 1} tokens, the context has {tokens_left} left"
        return ""

    def missing(self, types) -> int:
        """How many rooms a plan with rooms of these types lacks, or has too many of.

        >>> Programme.parse("bathroom=2,second>=1,balcony<=0").missing([RoomType.BALCONY])
        4
        """
        counts = np.bincount([int(t) for t in types], minlength=len(RoomType))
        return sum(max(0, lo - int(c)) + (max(0, int(c) - hi) if hi is not None else 0)
                   for c, lo, hi in zip(counts, self.minimum, self.maximum))

    def satisfied_by(self, types) -> bool:
        """Does a plan with rooms of these types meet the programme?"""
        return not self.shortfall(types)

    def shortfall(self, types) -> str:
        """What a plan with rooms of these types lacks (or has too many of), "" when it meets the
        programme.

        >>> Programme.parse("bathroom=2,second>=1").shortfall([RoomType.BATHROOM, RoomType.LIVING])
        'bathroom 1 of 2, second 0 of at least 1'
        """
        counts = np.bincount([int(t) for t in types], minlength=len(RoomType))
        out = []
        for t in RoomType:
            c, lo, hi = int(counts[t]), self.minimum[t], self.maximum[t]
            if c < lo or (hi is not None and c > hi):
                want = f"{lo}" if hi == lo else f"at least {lo}" if c < lo else f"at most {hi}"
                out.append(f"{t.name.lower()} {c} of {want}")
        return ", ".join(out)
