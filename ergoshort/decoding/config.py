"""What the constrained decoder is told: one frozen configuration, its named presets, and the
cache key that names the plans it writes.

>>> CONSTRAINED.backtrack, BEST_OF.temperature, BEST_OF.reserve
(24, 0.7, True)
>>> DecoderConfig().replace(backtrack=3).backtrack
3
>>> DecoderConfig().replace(backtracks=3)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
ValueError: unknown decoder setting 'backtracks'; settings: access, backtrack, front_door, gap, ...
>>> CONSTRAINED.cache_key() == CONSTRAINED.replace().cache_key() != BEST_OF.cache_key()
True
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field

from ..core.plan import RoomType
from ..knowledge.plausible import PlausibleProgramme
from ..knowledge.programme import Programme
from .room_sizes import RoomSizes

# The rule set's version: raised whenever a rule changes which plans a configuration writes, so
# that cached generations (`experiment.generated`) made by other rules are not reused.
RULESET_VERSION = 23


@dataclass(frozen=True)
class DecoderConfig:
    """Settings of one constrained decoding. Rules that are on or off are fields here, read by
    the rule that owns them; the rules themselves never keep flags of their own."""
    max_retries: int = 8            # rollbacks a plan may make before it ends where it stands
    max_vertices: int = 40          # a room that reaches this many vertices unclosed is stuck
    gap: int | None = None          # narrowest leftover an edge may leave (None: the smallest room's width)
    programme: Programme = field(default_factory=Programme)
    reserve: bool = False           # a closing room keeps a place (a rectangle) for each lacking required room
    keep_always: bool = False       # a closing room keeps a place for each always-there room the plan lacks
    avoid_slivers: bool = False     # prefer edges that leave no sliver beside them
    required_first: bool = False    # while a required room is lacking and fits, new rooms are of its type
    backtrack: int = 0              # rooms a plan may give back, in all, to make a place for a lacking one
    last_try: bool = True           # out of retries, a lacking required room gets one try as a rectangle
    temperature: float = 1.0        # sampling only
    top_p: float = 0.9              # sampling only
    sizes: RoomSizes | None = None  # None: the shipped `room_sizes.json`
    plausible: bool = True          # the plausible programme's rules (`rules/plausible.py`)
    last_region: bool = True        # a plan about to end writes its free regions as its last rooms
    tile: bool = True               # a closing room takes the leftovers beside it that no room can take
    largest: tuple[str, ...] | bool = ()   # types whose rooms close no larger than their largest area (True: all)
    plausible_fallback: bool = False   # best of N: a prompt with no plausible draw gets a constrained decoding too
    plausible_programme: PlausibleProgramme | None = None   # None: the shipped `plausible.json`
    front_door: bool = True         # the front door opens into circulation (`rules/front_door.py`)
    access: bool = True             # private rooms border circulation (`rules/access.py`)

    def replace(self, **changes) -> "DecoderConfig":
        names = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in names:
                known = ", ".join(sorted(names - {"avoid_slivers"}))
                raise ValueError(f"unknown decoder setting {k!r}; settings: {known}")
        if isinstance(changes.get("programme"), str):
            changes["programme"] = Programme.parse(changes["programme"])
        if changes.get("programme") is None and "programme" in changes:
            changes["programme"] = Programme()
        return dataclasses.replace(self, **changes)

    def __post_init__(self):
        # `largest` as type names ("kitchen", "kitchen,bathroom" or a sequence), checked here
        if not isinstance(self.largest, bool):
            names = self.largest.split(",") if isinstance(self.largest, str) else self.largest
            names = tuple(n.strip().lower() for n in names if n.strip())
            unknown = [n for n in names if n.upper() not in RoomType.__members__]
            if unknown:
                raise ValueError(f"largest: unknown room type {unknown[0]!r}; types: "
                                 + ", ".join(t.name.lower() for t in RoomType))
            object.__setattr__(self, "largest", names)

    def settings(self) -> dict:
        """The fields that differ from the defaults (what a preset changes).

        >>> BEST_OF.settings()
        {'reserve': True, 'required_first': True, 'temperature': 0.7, 'largest': ('kitchen', 'master'), 'plausible_fallback': True}
        """
        base = DecoderConfig()
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if getattr(self, f.name) != getattr(base, f.name)}

    def capped_types(self) -> list[RoomType]:
        """The types `largest` caps at their largest plausible area.

        >>> [t.name for t in CONSTRAINED.capped_types()]
        ['KITCHEN', 'MASTER']
        >>> DecoderConfig(largest="Kitchen, bathroom").largest
        ('kitchen', 'bathroom')
        """
        if isinstance(self.largest, bool):
            return list(RoomType) if self.largest else []
        return [RoomType[name.upper()] for name in self.largest]

    def room_sizes(self) -> RoomSizes:
        return self.sizes or RoomSizes.load()

    def plausible_limits(self) -> PlausibleProgramme:
        return self.plausible_programme or PlausibleProgramme.load()

    def cache_key(self) -> str:
        """A short name of what this configuration writes: every field that changes plans, and
        the rule set's version."""
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        if not fields["plausible_fallback"]:
            del fields["plausible_fallback"]    # off, it changes no plan: the keys from before it stand
        fields["programme"] = str(fields["programme"])
        fields["sizes"] = self.room_sizes().to_dict()
        fields["plausible_programme"] = self.plausible_limits().to_dict() if self.plausible else None
        text = json.dumps({"rules": RULESET_VERSION, **fields}, sort_keys=True, default=str)
        return f"r{RULESET_VERSION}-" + hashlib.blake2b(text.encode(), digest_size=5).hexdigest()


# Every constrained decoding: a plan that would end lacking a required room or its living room
# may give rooms back, and its rooms keep a place for an always-there room (the living room, a
# bathroom) until it has one. Kitchens and master rooms close no larger than the 99th
# percentile of their type in training: the model writes kitchens larger than real ones, more
# than any other common type, and a first master room at times so large that no place is left
# for the kitchen and the living room.
CONSTRAINED = DecoderConfig(backtrack=24, keep_always=True, largest=("kitchen", "master"))
# Best of N's draws: cooler samples (at 1.0 most draws use up their retries), the required rooms
# first and kept space for (which a single draw pays for in coverage and the selection recovers),
# no rooms given back (which costs the draws coverage); a prompt none of whose draws is a
# plausible apartment also gets the constrained decoding, give-back and all, to rank with them.
BEST_OF = DecoderConfig(temperature=0.7, required_first=True, reserve=True, backtrack=0, largest=("kitchen", "master"),
                        plausible_fallback=True)
PRESETS = {"constrained": CONSTRAINED, "best-of": BEST_OF}
