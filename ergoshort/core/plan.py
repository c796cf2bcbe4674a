"""The floor plan model: rooms, front door and boundary on RPLAN's integer grid.

A plan is plain data (tuples of integer points); geometry questions are answered by shapely
polygons built on demand, in grid units or in metres (256 grid units = 18 m).
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Iterable, Iterator

from .errors import UserError
from .safefile import atomic_write  # noqa: F401  (the writer of every output; re-exported here)

GRID = 256                      # coordinates are integers in 0..GRID-1
METRES_PER_UNIT = 18.0 / GRID   # RPLAN: 256 grid units span 18 m

Point = tuple[int, int]


class RoomType(IntEnum):
    """RPLAN's 13 room categories, in RPLAN's order."""
    LIVING = 0
    MASTER = 1
    KITCHEN = 2
    BATHROOM = 3
    DINING = 4
    CHILD = 5
    STUDY = 6
    SECOND = 7
    GUEST = 8
    BALCONY = 9
    ENTRANCE = 10
    STORAGE = 11
    WALL_IN = 12

    @property
    def label(self) -> str:
        return _LABELS[self]

    @property
    def color(self) -> str:
        return _COLORS[self]


_LABELS = {
    RoomType.LIVING: "living room", RoomType.MASTER: "master room", RoomType.KITCHEN: "kitchen",
    RoomType.BATHROOM: "bathroom", RoomType.DINING: "dining room", RoomType.CHILD: "child room",
    RoomType.STUDY: "study room", RoomType.SECOND: "second room", RoomType.GUEST: "guest room",
    RoomType.BALCONY: "balcony", RoomType.ENTRANCE: "entrance", RoomType.STORAGE: "storage",
    RoomType.WALL_IN: "wall-in",
}
# The paper's room colours (its LaTeX \definecolor lines).
# Fills of the figures and exports: every pair of types at least 15 CIELAB ΔE apart for typical
# vision and for simulated protanopia, deuteranopia and tritanopia (`io.cvd`; a test holds it),
# light enough for black labels, each near its earlier hue
_COLORS = {
    RoomType.LIVING: "#87A5FF", RoomType.MASTER: "#D27869", RoomType.KITCHEN: "#C3F0D2",
    RoomType.BATHROOM: "#FF96C3", RoomType.DINING: "#C3C3FF", RoomType.CHILD: "#E1B478",
    RoomType.STUDY: "#C378C3", RoomType.SECOND: "#B4B496", RoomType.GUEST: "#A5963C",
    RoomType.BALCONY: "#78FFFF", RoomType.ENTRANCE: "#879696", RoomType.STORAGE: "#FFE187",
    RoomType.WALL_IN: "#E1F0B4",
}


class PlanError(UserError, ValueError):
    """A plan that breaks the format; the message names the plan, the file and the reason."""


def signed_area2(points: Iterable[Point]) -> int:
    """Twice the shoelace area; positive for the project's canonical orientation.

    >>> signed_area2([(0, 0), (2, 0), (2, 1), (0, 1)])
    4
    >>> signed_area2([])
    0
    """
    pts = list(points)
    return sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1]))


def canonical_polygon(points: Iterable[Iterable[int]]) -> tuple[Point, ...]:
    """Drop a repeated closing vertex and repeated neighbours, orient to positive area and start
    at the smallest (x, y) vertex. Geometry is unchanged.

    >>> canonical_polygon([(2, 0), (0, 0), (0, 1), (2, 1), (2, 0)])
    ((0, 0), (2, 0), (2, 1), (0, 1))
    >>> canonical_polygon([])
    ()
    """
    pts = [(int(p[0]), int(p[1])) for p in points]
    pts = [p for i, p in enumerate(pts) if i == 0 or p != pts[i - 1]]
    while len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    if not pts:
        return ()
    if signed_area2(pts) < 0:
        pts.reverse()
    k = pts.index(min(pts))
    return tuple(pts[k:] + pts[:k])


def without_collinear(points: Iterable[Iterable[int]]) -> tuple[Point, ...]:
    """The canonical polygon with no vertex on a straight run (repeated vertices included):
    the same geometry with one vertex per corner.

    >>> without_collinear([(0, 0), (1, 0), (1, 0), (2, 0), (2, 1), (0, 1)])
    ((0, 0), (2, 0), (2, 1), (0, 1))
    """
    pts = list(canonical_polygon(points))
    i = 0
    while len(pts) >= 3 and i < len(pts):
        (ax, ay), (bx, by), (cx, cy) = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
        if (bx - ax) * (cy - by) - (by - ay) * (cx - bx) == 0:
            del pts[i]
            i = max(i - 1, 0)
        else:
            i += 1
    return canonical_polygon(pts)


def canonical_door(a: Iterable[int], b: Iterable[int]) -> tuple[Point, Point]:
    pa, pb = (int(a[0]), int(a[1])), (int(b[0]), int(b[1]))
    return (pa, pb) if pa <= pb else (pb, pa)


@dataclass(frozen=True)
class Room:
    type: RoomType
    polygon: tuple[Point, ...]

    def canonical(self) -> "Room":
        return Room(self.type, canonical_polygon(self.polygon))


@dataclass(frozen=True)
class FrontDoor:
    a: Point
    b: Point

    @property
    def points(self) -> tuple[Point, Point]:
        return (self.a, self.b)

    def canonical(self) -> "FrontDoor":
        return FrontDoor(*canonical_door(self.a, self.b))


@dataclass(frozen=True)
class FloorPlan:
    boundary: tuple[Point, ...]
    door: FrontDoor
    rooms: tuple[Room, ...] = ()
    id: str = ""
    extra: dict = field(default_factory=dict, compare=False, repr=False)  # round-tripped keys

    # --- construction -------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: dict, where: str = "") -> "FloorPlan":
        """Build and validate a plan from its JSON form; errors name the plan and `where`."""
        pid = str(d.get("id", "")) if isinstance(d, dict) else ""
        try:
            if not isinstance(d, dict):
                raise PlanError(f"a plan is a JSON object, got {type(d).__name__}")
            record_id(d)
            for key in ("boundary", "door"):
                if key not in d:
                    raise PlanError(f"missing key {key!r}")
            door = d["door"]
            if not isinstance(door, (list, tuple)) or len(door) != 2:
                raise PlanError(f"the front door must be two points, got {_short(door)}")
            rooms = []
            raw_rooms = d.get("rooms", [])
            if not isinstance(raw_rooms, (list, tuple)):
                raise PlanError(f"'rooms' must be a list of rooms, got {_short(raw_rooms)}")
            for i, r in enumerate(raw_rooms):
                if not isinstance(r, dict) or "type" not in r or "polygon" not in r:
                    raise PlanError(f"room {i} must have 'type' and 'polygon'")
                t = r["type"]
                if isinstance(t, bool) or not isinstance(t, int) or not 0 <= t < len(RoomType):
                    raise PlanError(f"room {i} has unknown room type {t!r} (0..{len(RoomType) - 1})")
                rooms.append(Room(RoomType(t), _points(r["polygon"], f"room {i}")))
            a, b = _points(door, "front door")
            extra = {k: v for k, v in d.items() if k not in ("id", "boundary", "door", "rooms")}
            plan = cls(_points(d["boundary"], "boundary"), FrontDoor(a, b), tuple(rooms), pid, extra)
        except PlanError as e:
            raise PlanError(_where(pid, where) + str(e)) from None
        problems = plan.problems()
        if problems:
            raise PlanError(_where(pid, where) + "; ".join(problems))
        return plan

    def to_dict(self) -> dict:
        d = {"id": self.id, "boundary": [list(p) for p in self.boundary],
             "door": [list(self.door.a), list(self.door.b)],
             "rooms": [{"type": int(r.type), "polygon": [list(p) for p in r.polygon]} for r in self.rooms]}
        d.update(self.extra)
        return d

    def canonical(self) -> "FloorPlan":
        return FloorPlan(canonical_polygon(self.boundary), self.door.canonical(),
                         tuple(r.canonical() for r in self.rooms), self.id, self.extra)

    def replace(self, **kw) -> "FloorPlan":
        fields = dict(boundary=self.boundary, door=self.door, rooms=self.rooms, id=self.id, extra=self.extra)
        fields.update(kw)
        return FloorPlan(**fields)

    # --- validation ---------------------------------------------------------------------
    def problems(self) -> list[str]:
        """What breaks the format (not geometric validity, which metrics judge)."""
        out = []
        out += _point_problems(self.boundary, "boundary", min_vertices=3)
        out += _point_problems(self.door.points, "front door", min_vertices=2)
        for i, r in enumerate(self.rooms):
            if not isinstance(r.type, RoomType):
                out.append(f"room {i} has unknown room type {r.type!r}")
            out += _point_problems(r.polygon, f"room {i} ({RoomType(r.type).label})", min_vertices=3)
        return out

    # --- geometry -----------------------------------------------------------------------
    def boundary_polygon(self, unit: str = "grid"):
        return _shapely_polygon(self.boundary, unit)

    def room_polygons(self, unit: str = "grid") -> list:
        return [_shapely_polygon(r.polygon, unit) for r in self.rooms]

    def door_segment(self, unit: str = "grid"):
        from shapely.geometry import LineString
        s = _scale(unit)
        return LineString([(x * s, y * s) for x, y in self.door.points])

    def rooms_of(self, *types: RoomType) -> list[Room]:
        return [r for r in self.rooms if r.type in types]


def _scale(unit: str) -> float:
    if unit == "grid":
        return 1.0
    if unit in ("m", "metres", "meters"):
        return METRES_PER_UNIT
    raise ValueError(f"unknown unit {unit!r}: use 'grid' or 'm'")


def _shapely_polygon(points, unit):
    from shapely.geometry import Polygon
    s = _scale(unit)
    return Polygon([(x * s, y * s) for x, y in points])


def _short(v, n=60) -> str:
    t = json.dumps(v) if not isinstance(v, str) else v
    return t if len(t) <= n else t[: n - 3] + "..."


def _where(pid: str, where: str) -> str:
    parts = [p for p in (where, f"plan {pid!r}" if pid else "") if p]
    return (", ".join(parts) + ": ") if parts else ""


def _points(raw, what: str) -> tuple[Point, ...]:
    if not isinstance(raw, (list, tuple)):
        raise PlanError(f"{what} must be a list of [x, y] points, got {_short(raw)}")
    pts = []
    for k, p in enumerate(raw):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise PlanError(f"{what} point {k} must be [x, y], got {_short(p)}")
        for v in p:
            if isinstance(v, bool) or not (isinstance(v, int) or (isinstance(v, float) and v.is_integer())):
                raise PlanError(f"{what} point {k} has non-integer coordinate {v!r}")
        pts.append((int(p[0]), int(p[1])))
    return tuple(pts)


def _point_problems(pts, what: str, min_vertices: int) -> list[str]:
    out = []
    if what == "front door" and len(pts) != 2:
        out.append(f"front door must be two points, got {len(pts)}")
    elif len(pts) < min_vertices:
        out.append(f"{what} has {len(pts)} vertices, needs at least {min_vertices}")
    for k, (x, y) in enumerate(pts):
        if not (0 <= x < GRID and 0 <= y < GRID):
            out.append(f"{what} point {k} ({x}, {y}) is outside the grid 0..{GRID - 1}")
            break
    return out


# --- JSON Lines ---------------------------------------------------------------------------

# errors a plan may carry (the plan is there, short of a guarantee)
PLAN_FLAWS = ("uncovered", "implausible", "lacking")


@dataclass(frozen=True)
class Generated:
    """One line of a generated-plans file: the plan drawn for a prompt, or why there is none, or
    a plan with what it falls short of.

    `error` is "code: reason" (a `tokens.ParseError` code such as `missing_eos`, or a prompt
    problem such as `prompt_too_long`); `ids` keeps the token ids of a sequence that did not
    parse, so that an evaluation protocol with other parsing rules can read it again. A plan
    may carry errors of `PLAN_FLAWS` (`uncovered`: the constrained decoder could not tile the
    boundary; `implausible`: the plan fails a check of the plausible programme; `lacking`: it has
    no kitchen, bathroom or sleeping room), joined by "; "
    (`flaws`): the plan is there, and it is not passed off as finished.
    On disk (docs/formats.md): a plan's JSON (with "error" for a flawed one), or {"id", "error", "ids"}.

    >>> g = Generated.from_dict({"id": "7", "error": "missing_eos: no EOS in 320 tokens", "ids": [1, 3]})
    >>> g.code, g.plan is None, Generated.from_dict(g.to_dict()) == g
    ('missing_eos', True, True)
    """
    id: str
    plan: FloorPlan | None = None
    error: str | None = None
    ids: tuple[int, ...] = ()

    def __post_init__(self):
        if self.plan is None and self.error is None:
            raise ValueError(f"generated record {self.id!r}: needs a plan or an error")
        if self.plan is not None and self.error is not None and not set(self.flaws) <= set(PLAN_FLAWS):
            raise ValueError(f"generated record {self.id!r}: a plan may carry only the errors {', '.join(PLAN_FLAWS)}")

    @property
    def code(self) -> str | None:
        return self.error.split(":", 1)[0] if self.error else None

    @property
    def flaws(self) -> tuple[str, ...]:
        """The codes of the `PLAN_FLAWS` a plan's record carries (none: a finished plan)."""
        if self.plan is None or not self.error:
            return ()
        return tuple(part.split(":", 1)[0] for part in self.error.split("; "))

    def to_dict(self) -> dict:
        if self.plan is not None:
            return {**self.plan.to_dict(), **({"error": self.error} if self.error else {})}
        return {"id": self.id, "error": self.error, **({"ids": list(self.ids)} if self.ids else {})}

    @classmethod
    def from_dict(cls, obj: dict, where: str = "") -> "Generated":
        """A record as `to_dict` writes it; a plan line of a plain plans file reads as a plan."""
        if isinstance(obj, dict) and "error" in obj and "boundary" in obj:
            plan = FloorPlan.from_dict({k: v for k, v in obj.items() if k != "error"}, where=where)
            return cls(plan.id, plan, str(obj["error"]))
        if isinstance(obj, dict) and "error" in obj:
            ids = obj.get("ids") or ()
            if not (isinstance(ids, list | tuple) and all(isinstance(t, int) for t in ids)):
                raise PlanError(f"{where}: 'ids' must be a list of token ids")
            return cls(record_id(obj, where), None, str(obj["error"]), tuple(ids))
        plan = FloorPlan.from_dict(obj, where=where)
        return cls(plan.id, plan)


def record_id(d: dict, where: str = "") -> str:
    """A record's id as the input gives it: a string, or a whole number written as one. A
    missing or null id is a PlanError: ids name generated plans and pair them with prompts.

    >>> record_id({"id": 7}), record_id({"id": "a7"})
    ('7', 'a7')
    """
    v = d.get("id")
    if isinstance(v, str) and v.strip() and len(v) <= 200:
        return v
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    what = "is missing" if "id" not in d else f"{json.dumps(v)[:60]} is not a non-empty string of at most 200 characters"
    raise PlanError(f"{where + ': ' if where else ''}the id {what}")


def iter_generated(path: str | os.PathLike) -> Iterator[tuple[int, Generated, str | None]]:
    """(line number, record, None) for every line of a generated (or plain) plans file; a
    malformed line gives an error record (code `malformed`) and its message as the third item."""
    for n, obj, err in iter_records(path):
        if err is None:
            try:
                yield n, Generated.from_dict(obj, where=f"{path}:{n}"), None
                continue
            except PlanError as e:
                err = str(e)
        yield n, Generated(f"line-{n}", None, f"malformed: {err}"), err


def read_generated(path: str | os.PathLike, problems: list[str] | None = None) -> list[Generated]:
    """Every record of a generated (or plain) plans file in order; the messages of malformed
    lines go to `problems`."""
    out = []
    for _, g, err in iter_generated(path):
        if err is not None and problems is not None:
            problems.append(err)
        out.append(g)
    return out


MAX_LINE_BYTES = 1 << 20      # a plan is a few kB; a longer line is not one (e.g. /dev/zero)
SETTINGS_KEY = "ergoshort_settings"    # the first line of a generated file: what made it


def read_settings(path: str | os.PathLike) -> dict | None:
    """The settings record a generated file starts with (`outfile.settings`), or None."""
    for n, obj, _ in iter_records(path, settings=True):
        return obj[SETTINGS_KEY] if isinstance(obj, dict) and SETTINGS_KEY in obj else None
    return None


def iter_records(path: str | os.PathLike, settings: bool = False) -> Iterator[tuple[int, dict | None, str | None]]:
    """(line number, parsed object or None, error or None) for every non-empty line but a
    settings record (unless `settings`). A device or a FIFO, and a line longer than
    MAX_LINE_BYTES, are PlanErrors: neither is a plans file, and reading one could take all
    memory or never end."""
    from .safefile import special_kind
    kind = special_kind(path)
    if kind:
        raise PlanError(f"{path}: is a {kind}, not a plans file")
    with open(path, "rb") as f:
        for n, raw in enumerate(iter(lambda: f.readline(MAX_LINE_BYTES + 1), b""), 1):
            if len(raw) > MAX_LINE_BYTES:
                raise PlanError(f"{path}:{n}: line longer than {MAX_LINE_BYTES} bytes; not a plans file")
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError as e:
                yield n, None, f"{path}:{n}: not UTF-8 text (byte {e.start}: {e.reason})"
                continue
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
                if settings or not (isinstance(obj, dict) and SETTINGS_KEY in obj):
                    yield n, obj, None
            except json.JSONDecodeError as e:
                yield n, None, f"{path}:{n}: malformed JSON ({e.msg} at column {e.colno})"
            except RecursionError:
                yield n, None, f"{path}:{n}: JSON nested too deeply to read"


def iter_plans(path: str | os.PathLike) -> Iterator[tuple[FloorPlan | None, str | None, bool]]:
    """(plan, None, False) for every good line; (None, message, unparsed) for a bad one, where
    `unparsed` marks a generated line that carries an "error" rather than a malformed one."""
    for n, g, err in iter_generated(path):
        if g.plan is not None:
            yield g.plan, None, False
        elif err is None:
            yield None, f"{path}:{n}: plan {g.id!r} did not parse: {g.error}", True
        else:
            yield None, err, False


def read_jsonl(path: str | os.PathLike, skip_errors: bool = False, errors: list | None = None,
               limit: int | None = None) -> list[FloorPlan]:
    """Read plans; a bad line raises PlanError naming file, line and plan, or with
    `skip_errors` is appended to `errors` (if given) and skipped. Lines of generated files that
    carry an "error" (unparsable sequences) are skipped the same way."""
    plans = []
    for plan, err, _ in iter_plans(path):
        if limit is not None and len(plans) >= limit:
            break
        if plan is not None:
            plans.append(plan)
            continue
        if not skip_errors:
            raise PlanError(err)
        if errors is not None:
            errors.append(err)
    return plans


def write_jsonl(path: str | os.PathLike, plans: Iterable[FloorPlan | Generated | dict]) -> Path:
    return atomic_write(path, (json.dumps(p if isinstance(p, dict) else p.to_dict(),
                                               separators=(",", ":")) + "\n" for p in plans))
