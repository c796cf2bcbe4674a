"""Plan <-> token sequence, with the xy-index and vertex-index that the model embeds.

Sequence (docs/sequence.md): BOS, BOUNDARY, x1, y1, ..., DOOR, x1, y1, x2, y2, ROOM<t>, x, y, ...,
EOS. xy-index: 1 on x, 2 on y, 0 elsewhere. Vertex-index: k on both coordinates of the k-th vertex
of a segment, 0 on every other token.

This module is the one owner of the grammar: token ids, the index rule (batched for numpy and
torch, and incrementally for decoding), the context length and sequence lengths. Everything else
imports it from here.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from .errors import UserError
from .plan import GRID, FloorPlan, FrontDoor, Generated, PlanError, Room, RoomType

PAD, BOS, EOS, BOUNDARY, DOOR = 0, 1, 2, 3, 4
ROOM_BASE = 5                              # ROOM<t> = ROOM_BASE + t
N_ROOM_TYPES = len(RoomType)
COORD_BASE = ROOM_BASE + N_ROOM_TYPES      # coordinate v = COORD_BASE + v
VOCAB_SIZE = COORD_BASE + GRID             # 274
CONTEXT_LENGTH = 320                       # the paper's context length (tokens per plan, EOS included)
DOOR_TOKENS = 5                            # DOOR, x1, y1, x2, y2: a prompt ends with these
SPECIAL_NAMES = {PAD: "PAD", BOS: "BOS", EOS: "EOS", BOUNDARY: "BOUNDARY", DOOR: "DOOR"}


# Every code `decode` raises a ParseError with (docs/formats.md lists what each means).
PARSE_ERRORS = ("empty", "unknown_token", "missing_bos", "missing_eos", "after_eos", "misplaced_token",
                "missing_boundary", "missing_door", "odd_coordinates", "door_points", "too_few_vertices",
                "no_rooms", "invalid_plan")


def room_token(t: int) -> int:
    return ROOM_BASE + int(t)


def coord_token(v: int) -> int:
    return COORD_BASE + int(v)


def is_coord(ids):
    """Coordinate tokens (numpy or torch arrays, or ints)."""
    return (ids >= COORD_BASE) & (ids < VOCAB_SIZE)


def is_room_type(ids):
    """ROOM<t> tokens (numpy or torch arrays, or ints)."""
    return (ids >= ROOM_BASE) & (ids < COORD_BASE)


def is_segment_start(ids):
    """Tokens that open a segment: BOUNDARY, DOOR or ROOM<t>."""
    return (ids == BOUNDARY) | (ids == DOOR) | is_room_type(ids)


def segment_length(n_points: int) -> int:
    """Tokens of one segment: its type token and two coordinates per point."""
    return 1 + 2 * n_points


def sequence_length(n_boundary: int, room_sizes) -> int:
    """Tokens of a whole plan (BOS ... EOS) from its boundary's and rooms' vertex counts.

    >>> sequence_length(4, [4, 6])
    38
    """
    return 1 + segment_length(n_boundary) + segment_length(2) + sum(segment_length(n) for n in room_sizes) + 1


def next_indices(run):
    """Incremental index rule: (xy, vertex) of a token that is the `run`-th coordinate in a row
    (run = 0 for a non-coordinate token). Works on ints, numpy and torch arrays alike.

    >>> next_indices(1), next_indices(2), next_indices(3), next_indices(0)
    ((1, 1), (2, 1), (1, 2), (0, 0))
    """
    xy = (2 - run % 2) * (run > 0)
    vertex = ((run + 1) // 2) * (run > 0)
    return xy, vertex


def token_name(t: int) -> str:
    if t in SPECIAL_NAMES:
        return SPECIAL_NAMES[t]
    if ROOM_BASE <= t < COORD_BASE:
        return f"ROOM<{RoomType(t - ROOM_BASE).name.lower()}>"
    if COORD_BASE <= t < VOCAB_SIZE:
        return str(t - COORD_BASE)
    return f"<unknown {t}>"


class Encoded(NamedTuple):
    ids: np.ndarray      # int64 token ids
    xy: np.ndarray       # 0 / 1 (x) / 2 (y)
    vertex: np.ndarray   # 0 on non-coordinates, k on the k-th vertex of its segment


class ParseError(UserError, ValueError):
    """A token sequence that is not a plan. `code` is a stable reason name, `position` the index."""

    def __init__(self, code: str, message: str, position: int | None = None):
        assert code in PARSE_ERRORS, code
        super().__init__(message if position is None else f"{message} (at token {position})")
        self.code, self.position = code, position


def _segment(kind: int, points) -> list[int]:
    out = [kind]
    for x, y in points:
        out += [coord_token(x), coord_token(y)]
    return out


def encode_ids(plan: FloorPlan, rooms: bool = True, eos: bool = True) -> list[int]:
    """Token ids of a plan (as stored: call `plan.canonical()` first for canonical order).
    With rooms=False, eos=False it is the prompt: boundary and front door only."""
    ids = [BOS] + _segment(BOUNDARY, plan.boundary) + _segment(DOOR, plan.door.points)
    if rooms:
        for r in plan.rooms:
            ids += _segment(room_token(r.type), r.polygon)
    if eos:
        ids.append(EOS)
    return ids


def coordinate_runs(ids):
    """Per position, how many coordinates in a row end there (0 on non-coordinates); numpy or
    torch, last axis = sequence."""
    if _is_torch(ids):
        import torch
        coord = is_coord(ids)
        pos = torch.arange(ids.shape[-1], device=ids.device).expand_as(ids)
        last_break = torch.cummax(torch.where(coord, -1, pos), dim=-1).values
        return torch.where(coord, pos - last_break, 0)
    ids = np.asarray(ids)
    coord = is_coord(ids)
    pos = np.broadcast_to(np.arange(ids.shape[-1]), ids.shape)
    # index of the last non-coordinate token at or before each position
    last_break = np.maximum.accumulate(np.where(coord, -1, pos), axis=-1)
    return np.where(coord, pos - last_break, 0)


def indices(ids):
    """xy-index and vertex-index of any id array (last axis = sequence), vectorised, for numpy
    arrays and torch tensors (returned in the same kind, int64).

    >>> xy, v = indices(np.array([BOS, BOUNDARY, 18, 19, 20, 21, EOS]))
    >>> xy.tolist(), v.tolist()
    ([0, 0, 1, 2, 1, 2, 0], [0, 0, 1, 1, 2, 2, 0])
    """
    xy, vertex = next_indices(coordinate_runs(ids))
    if _is_torch(ids):
        import torch
        return xy.to(torch.long), vertex.to(torch.long)
    return np.asarray(xy, np.int64), np.asarray(vertex, np.int64)


def _is_torch(x) -> bool:
    return type(x).__module__.startswith("torch")


def encode(plan: FloorPlan, rooms: bool = True, eos: bool = True) -> Encoded:
    ids = np.asarray(encode_ids(plan, rooms, eos), dtype=np.int64)
    xy, vertex = indices(ids)
    return Encoded(ids, xy, vertex)


def _unpadded(ids) -> list[int]:
    """The ids as ints, trailing PAD removed."""
    seq = [int(t) for t in np.asarray(ids).reshape(-1)]
    while seq and seq[-1] == PAD:
        seq.pop()
    return seq


def decode(ids: Sequence[int], plan_id: str = "", cut_off: bool = False) -> FloorPlan:
    """Parse a token sequence into a plan or raise ParseError with a precise reason.
    Trailing PAD is ignored; the sequence must run BOS ... EOS.

    `cut_off=True` reads a sequence without EOS (cut off at the context length) the way the
    paper's evaluation does: as if it ended there, a last room token with no coordinates
    dropped; a last room cut to an odd number of coordinates or fewer than 3 vertices still
    makes it unparsable.

    >>> seq = encode_ids(FloorPlan(((0, 0), (9, 0), (9, 9)), FrontDoor((0, 0), (5, 0)), (Room(RoomType.LIVING, ((0, 0), (9, 0), (9, 9))),)))
    >>> len(decode(seq[:-1] + [room_token(2)], cut_off=True).rooms)
    1
    """
    seq, end = _framed(ids, cut_off)
    segments = _segments(seq, end)
    boundary = _points(*segments[0])
    door = _points(*segments[1])
    rooms = tuple(Room(RoomType(t - ROOM_BASE), _points(t, i, v)) for t, i, v in segments[2:])
    if not rooms:
        raise ParseError("no_rooms", "plan has no rooms", end)
    plan = FloorPlan(boundary, FrontDoor(*door), rooms, plan_id)
    problems = plan.problems()
    if problems:  # unreachable by construction; kept so decode never raises anything else
        raise ParseError("invalid_plan", "; ".join(problems))
    return plan


def _framed(ids: Sequence[int], cut_off: bool) -> tuple[list[int], int]:
    """(the sequence without trailing PAD, the index of its EOS), where it runs BOS ... EOS over
    known tokens; with `cut_off`, a sequence without EOS ends where it stops (`decode`)."""
    seq = _unpadded(ids)
    if cut_off and seq and EOS not in seq:
        if len(seq) > 1 and ROOM_BASE <= seq[-1] < COORD_BASE:
            seq.pop()
        seq.append(EOS)
    for i, t in enumerate(seq):
        if not 0 <= t < VOCAB_SIZE:
            raise ParseError("unknown_token", f"token id {t} is outside the vocabulary 0..{VOCAB_SIZE - 1}", i)
    if not seq:
        raise ParseError("empty", "empty sequence")
    if seq[0] != BOS:
        raise ParseError("missing_bos", f"sequence starts with {token_name(seq[0])}, not BOS", 0)
    if EOS not in seq:
        raise ParseError("missing_eos", f"no EOS in {len(seq)} tokens (sequence cut off?)")
    end = seq.index(EOS)
    if end != len(seq) - 1:
        raise ParseError("after_eos", f"{token_name(seq[end + 1])} after EOS", end + 1)
    return seq, end


def _segments(seq: list[int], end: int) -> list[tuple[int, int, list[int]]]:
    """(type token, position, coordinate values) of each segment between BOS and EOS: the
    boundary first, the front door second, then rooms."""
    segments: list[tuple[int, int, list[int]]] = []
    for i in range(1, end):
        t = seq[i]
        if COORD_BASE <= t:
            if not segments:
                raise ParseError("misplaced_token", f"coordinate {t - COORD_BASE} before any segment", i)
            segments[-1][2].append(t - COORD_BASE)
        elif t in (BOUNDARY, DOOR) or ROOM_BASE <= t < COORD_BASE:
            segments.append((t, i, []))
        else:
            raise ParseError("misplaced_token", f"{token_name(t)} inside the sequence", i)
    if not segments or segments[0][0] != BOUNDARY:
        got = token_name(segments[0][0]) if segments else "EOS"
        raise ParseError("missing_boundary", f"expected BOUNDARY first, got {got}", 1)
    if len(segments) < 2 or segments[1][0] != DOOR:
        got = token_name(segments[1][0]) if len(segments) > 1 else "EOS"
        pos = segments[1][1] if len(segments) > 1 else end
        raise ParseError("missing_door", f"expected DOOR after the boundary, got {got}", pos)
    for t, i, _ in segments[2:]:
        if t in (BOUNDARY, DOOR):
            raise ParseError("misplaced_token", f"second {token_name(t)} segment", i)
    return segments


def _points(t: int, i: int, vals: list[int]) -> tuple:
    """A segment's coordinates as points: pairs, two for the door, at least three otherwise."""
    name = "boundary" if t == BOUNDARY else "front door" if t == DOOR else f"room {token_name(t)}"
    if len(vals) % 2:
        raise ParseError("odd_coordinates", f"{name} has an odd number of coordinates ({len(vals)})", i)
    pts = tuple(zip(vals[0::2], vals[1::2]))
    if t == DOOR and len(pts) != 2:
        raise ParseError("door_points", f"front door has {len(pts)} points, needs exactly 2", i)
    if t != DOOR and len(pts) < 3:
        raise ParseError("too_few_vertices", f"{name} has {len(pts)} vertices, needs at least 3", i)
    return pts


def try_decode(ids: Sequence[int], plan_id: str = "") -> Generated:
    """The plan, or the reason it does not parse with the sequence's ids kept."""
    try:
        return Generated(plan_id, decode(ids, plan_id))
    except ParseError as e:
        return Generated(plan_id, None, f"{e.code}: {e}", tuple(_unpadded(ids)))


__all__ = ["PARSE_ERRORS", "PAD", "BOS", "EOS", "BOUNDARY", "DOOR", "ROOM_BASE", "COORD_BASE", "VOCAB_SIZE",
           "Encoded", "ParseError", "PlanError", "encode", "encode_ids", "decode", "try_decode",
           "indices", "next_indices", "coordinate_runs", "room_token", "coord_token", "token_name", "is_coord",
           "is_room_type", "is_segment_start", "segment_length", "sequence_length", "CONTEXT_LENGTH", "DOOR_TOKENS"]


def prompt_door(ids) -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The front door ((x1, y1), (x2, y2)) a prompt's ids give (the four coordinates after
    DOOR), None where it has none.

    >>> prompt_door([BOS, DOOR, COORD_BASE + 1, COORD_BASE + 2, COORD_BASE + 3, COORD_BASE + 2])
    ((1, 2), (3, 2))
    """
    ids = list(ids)
    if DOOR not in ids:
        return None
    at = ids.index(DOOR)
    xy = [t - COORD_BASE for t in ids[at + 1:at + 5]]
    if len(xy) < 4 or min(xy) < 0:
        return None
    return (xy[0], xy[1]), (xy[2], xy[3])
