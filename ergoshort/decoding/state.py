"""The decoding state of B plans as data, and its one transition (`advance`, a chosen token).

Per row: `free` (y, x) cells inside the boundary not yet taken by a closed room, the rooms closed
so far (`counts` per type, `history` of their interiors, so a plan can give rooms back), and the
room being written (`RoomPath`: its first, previous and earlier vertices, the lattice points it
visited and the partial winding numbers of its vertical edges, which give its interior when it
closes). What the retry policy remembers between rooms is apart, in `RetryMemory`; only
`backtrack.py` writes it. Rules read all of this and write none of it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import torch

from ..core import tokens as tk
from ..knowledge.livability import CIRCULATION
from ..evaluation.metrics import REQUIRED
from ..core.plan import METRES_PER_UNIT, RoomType
from ..knowledge.plausible import SMALL_ROOM_M2
from .config import DecoderConfig
from .grid import N, between, boundary_cells, door_cells

T = len(RoomType)
# 90th percentile of real rooms' vertex counts is 10: past this many, a room closes when it can
STEER_VERTICES = 12
# what `RetryMemory.forced` holds beside tokens: the room ends here (a type or EOS, as the masks
# allow); after CLOSE_LAST (the last region's) the plan gives no rooms back
CLOSE, CLOSE_LAST = -1, -2


@dataclass
class Tables:
    """What every row shares: the configuration as tensors on the decoding device."""
    config: DecoderConfig
    min_area: torch.Tensor          # (T,) cells
    min_width: torch.Tensor         # (T,) side of the largest square
    max_area: torch.Tensor          # (T,) cells (N * N: not capped, `largest`)
    typical_area: torch.Tensor      # (T,) cells: `RoomSizes.typical_area`
    prog_min: torch.Tensor          # (T,) the programme's minimum per type
    prog_max: torch.Tensor          # (T,) its maximum (N * N: none)
    required: torch.Tensor          # (3, T) the required groups: kitchen, bathroom, sleeping room
    groups: torch.Tensor            # (G, T) rooms a closing room must leave space for: programme, `reserve`, `keep_always`
    group_min: torch.Tensor         # (G,) rooms each group needs
    group_strict: torch.Tensor      # (G,) a programme group (always binding), not a required one
    hub: torch.Tensor               # (T,) the living room: may come first among the required rooms
    gap: int
    v: torch.Tensor                 # (N,) 0 .. N - 1
    band_edges_m2: torch.Tensor     # (K - 1,) the plausible programme's bands of boundary area ...
    band_max: torch.Tensor          # (K, T) ... and the most rooms of each type in each
    always: torch.Tensor            # (T,) types every plan has (the living room)
    usual: torch.Tensor             # (T,) types most plans have (a master room): a stuck one keeps its type
    outside: torch.Tensor           # (T,) types that lie on the outline
    rare: torch.Tensor              # (T,) types that are never the decoder's fallback
    circulation: torch.Tensor       # (T,) types the front door may open into (`livability.CIRCULATION`)

    @classmethod
    def build(cls, config: DecoderConfig, device) -> "Tables":
        sizes, prog = config.room_sizes(), config.programme
        plausible = _plausible_tables(config, device)
        required = torch.zeros(len(REQUIRED), T, dtype=torch.long, device=device)
        for i, g in enumerate(REQUIRED):
            required[i, [int(t) for t in g]] = 1
        min_area = torch.tensor(sizes.min_area, device=device)
        if config.plausible:
            min_area = min_area.clamp(min=math.ceil(SMALL_ROOM_M2 / METRES_PER_UNIT ** 2))
        minimums = [(t, n) for t, n in enumerate(prog.minimum) if n]
        groups = torch.zeros(len(minimums), T, dtype=torch.long, device=device)
        for i, (t, _) in enumerate(minimums):
            groups[i, t] = 1
        groups = torch.cat([groups, required]) if config.reserve else groups
        if config.keep_always:
            groups = torch.cat([groups, always_groups(plausible["always"])])
        hub = torch.zeros(T, dtype=torch.bool, device=device)
        hub[int(RoomType.LIVING)] = True
        max_area = torch.full((T,), N * N, device=device)
        if sizes.max_area:
            capped = [int(t) for t in config.capped_types()]
            max_area[capped] = torch.tensor(sizes.max_area, device=device)[capped]
        circulation = torch.zeros(T, dtype=torch.bool, device=device)
        circulation[[int(t) for t in CIRCULATION]] = True
        return cls(config, min_area, torch.tensor(sizes.min_width, device=device), max_area,
                   torch.tensor(sizes.typical_area(), device=device).maximum(min_area),
                   torch.tensor(prog.minimum, device=device),
                   torch.tensor([N * N if h is None else h for h in prog.maximum], device=device),
                   required, groups,
                   torch.tensor([n for _, n in minimums] + [1] * (len(groups) - len(minimums)), dtype=torch.long,
                                device=device),
                   torch.arange(len(groups), device=device) < len(minimums), hub,
                   sizes.smallest_width if config.gap is None else config.gap, torch.arange(N, device=device),
                   **plausible, circulation=circulation)

    @property
    def has_minimum(self) -> bool:
        return bool(self.prog_min.any())


def always_groups(always: torch.Tensor) -> torch.Tensor:
    """(G, T): one group per always-there type (the living room, a bathroom), as required
    groups are (kept a place for with `keep_always`, given rooms back for)."""
    return torch.eye(T, dtype=torch.long, device=always.device)[always]


def _plausible_tables(config: DecoderConfig, device) -> dict:
    """The plausible programme as tensors; the types a user's programme names are left to it
    (no count limit, not always there), and with `plausible` off nothing binds."""
    if not config.plausible:
        off = torch.zeros(T, dtype=torch.bool, device=device)
        return {"always": off, "usual": off, "band_edges_m2": torch.zeros(0, dtype=torch.float64, device=device),
                "band_max": torch.full((1, T), N * N, device=device), "outside": off, "rare": off}
    p = config.plausible_limits().leaving(config.programme.named())
    return {"always": torch.tensor(p.always, device=device), "usual": torch.tensor(p.usual, device=device),
            "band_edges_m2": torch.tensor(p.band_edges_m2, dtype=torch.float64, device=device),
            "band_max": torch.tensor(p.maximum, device=device), "outside": torch.tensor(p.outside, device=device),
            "rare": torch.tensor(p.rare, device=device)}


def _rows_of(obj, rows: torch.Tensor, fresh) -> None:
    """Rows `rows` of every per-row field of dataclass `obj` become the rows of `fresh`."""
    for f in dataclasses.fields(obj):
        mine, theirs = getattr(obj, f.name), getattr(fresh, f.name)
        if isinstance(mine, torch.Tensor):
            mine[rows] = theirs
        elif isinstance(mine, list):
            for i, r in enumerate(rows.tolist()):
                mine[r] = theirs[i]


def _box(cells: np.ndarray) -> np.ndarray:
    """y0, y1, x0, x1 of the true cells of `cells` (0, 0, 0, 0: none)."""
    ys, xs = np.nonzero(cells)
    if not len(ys):
        return np.zeros(4, np.int64)
    return np.array([ys.min(), ys.max() + 1, xs.min(), xs.max() + 1], np.int64)


def rows_kept(obj, rows: torch.Tensor):
    """Dataclass `obj` with only the rows `rows`, in their order, of each per-row field (a
    tensor or a list; other fields are shared)."""
    idx, kept = rows.tolist(), {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        kept[f.name] = v[rows] if isinstance(v, torch.Tensor) else [v[i] for i in idx] if isinstance(v, list) else v
    return dataclasses.replace(obj, **kept)


@dataclass
class RoomPath:
    """The room each row is writing (vertex k is the k-th (x, y) pair after its type token)."""
    in_room: torch.Tensor           # (B,) between a room's type token and its end
    n_coord: torch.Tensor           # (B,) coordinates written of this room
    room_type: torch.Tensor         # (B,)
    first_x: torch.Tensor
    first_y: torch.Tensor
    prev_x: torch.Tensor            # the last whole vertex
    prev_y: torch.Tensor
    pending_x: torch.Tensor         # an x waiting for its y
    back_x: torch.Tensor            # the vertex before the previous one ...
    back_y: torch.Tensor
    back2_x: torch.Tensor           # ... and the one before that (the narrow-space rule looks back)
    back2_y: torch.Tensor
    first_edge: torch.Tensor        # length of the first edge
    visited: torch.Tensor           # (B, y, x) lattice points on the path
    winding: torch.Tensor           # (B, y, x) int16: winding numbers of the vertical edges so far

    @classmethod
    def empty(cls, B: int, device) -> "RoomPath":
        z = lambda: torch.zeros(B, dtype=torch.long, device=device)
        return cls(torch.zeros(B, dtype=torch.bool, device=device), *(z() for _ in range(12)),
                   torch.zeros(B, N, N, dtype=torch.bool, device=device),
                   torch.zeros(B, N, N, dtype=torch.int16, device=device))

    @property
    def n_vertices(self) -> torch.Tensor:
        return self.n_coord // 2

    def next_is_x(self) -> torch.Tensor:
        """(B,) the next coordinate is an x (the codec's index rule, `tokens.next_indices`)."""
        return tk.next_indices(self.n_coord + 1)[0] == 1

    def leave(self, rows: torch.Tensor) -> None:
        """`rows` drop the room they are writing and stand between rooms."""
        self.visited[rows] = False
        self.winding[rows] = 0
        self.in_room[rows] = False
        self.n_coord[rows] = 0


@dataclass
class RetryMemory:
    """What the retry and give-back policy (`backtrack.py`) keeps per row between rooms."""
    forbidden: torch.Tensor         # (B, y, x) start points rolled back
    banned: torch.Tensor            # (B, T) types rolled back since the last closed room
    given_type: torch.Tensor        # (B, T) the type given back last: not next
    kept_tries: torch.Tensor        # (B, T) retries that kept their type since the last closed room
    rectangle: torch.Tensor         # (B,) the next lacking room is written as a rectangle
    lacking_first: torch.Tensor     # (B,) gave rooms back: writes its lacking rooms first
    retries_left: torch.Tensor      # (B,) rollbacks left
    backtrack_left: torch.Tensor    # (B,) rooms it may still give back
    given_back: torch.Tensor        # (B,) rooms given back so far
    rolled_back: torch.Tensor       # (B,) rooms rolled back so far
    forced: list                    # per row, the tokens of a room the tiling rules write, still to come
    tried: list                     # per row, the points (room serials) gone back to before
    best_kept: list                 # per row, the score of the best plan it had before giving back

    @classmethod
    def fresh(cls, B: int, config: DecoderConfig, device) -> "RetryMemory":
        full = lambda v: torch.full((B,), v, dtype=torch.long, device=device)
        flags = lambda *s: torch.zeros(B, *s, dtype=torch.bool, device=device)
        return cls(flags(N, N), flags(T), flags(T), torch.zeros(B, T, dtype=torch.long, device=device), flags(), flags(), full(config.max_retries),
                   full(config.backtrack), full(0), full(0), [[] for _ in range(B)], [set() for _ in range(B)], [(-1, -1, -1)] * B)


@dataclass
class DecodeState:
    tables: Tables
    free: torch.Tensor              # (B, y, x)
    outside: torch.Tensor           # (B, y, x) cells outside the boundary
    area: torch.Tensor              # (B,) the boundary's cells
    counts: torch.Tensor            # (B, T) closed rooms per type (kept rooms included)
    n_rooms: torch.Tensor           # (B,) rooms in the sequence
    done: torch.Tensor              # (B,) ended (EOS or PAD)
    history: list                   # per row, (interior, type, serial) of each room closed so far
    path: RoomPath
    retry: RetryMemory
    door: torch.Tensor              # (B, y, x) the cells just inside the front door (none: not known)
    door_box: torch.Tensor          # (B, 4) y0, y1, x0, x1: the box holding them (empty: none)
    serial: int = 0                 # one counter for the batch: room serials stay unique

    @classmethod
    def start(cls, boundaries: list, config: DecoderConfig, device, kept: list | None = None,
              tables: Tables | None = None, doors: list | None = None) -> "DecodeState":
        """B plans after their prompt (boundary + door, and with `kept` their kept rooms);
        `doors`: each prompt's front door ((x1, y1), (x2, y2)), None: not known."""
        B = len(boundaries)
        tables = tables or Tables.build(config, device)
        inside = [boundary_cells(b) for b in boundaries]
        free = torch.from_numpy(np.stack(inside)).to(device)
        doors = doors or [None] * B
        cells = np.stack([door_cells(d, c, 1) for d, c in zip(doors, inside)])
        door, box = torch.from_numpy(cells).to(device), torch.from_numpy(np.stack([_box(c) for c in cells])).to(device)
        outside = ~free
        area = free.flatten(1).sum(1)
        counts = torch.zeros(B, T, dtype=torch.long, device=device)
        n_rooms = torch.zeros(B, dtype=torch.long, device=device)
        for r, rooms in enumerate(kept or ()):      # lock and complete: kept rooms' cells are taken
            for t, polygon in rooms or ():
                free[r] &= ~torch.from_numpy(boundary_cells(polygon)).to(device)
                counts[r, int(t)] += 1
            n_rooms[r] = len(rooms or ())
        return cls(tables, free, outside, area, counts, n_rooms, torch.zeros(B, dtype=torch.bool, device=device),
                   [[] for _ in range(B)], RoomPath.empty(B, device), RetryMemory.fresh(B, config, device),
                   door, box)

    @property
    def B(self) -> int:
        return self.free.shape[0]

    def replace_rows(self, rows: torch.Tensor, fresh: "DecodeState") -> None:
        """Start `rows` over as the rows of `fresh` (new prompts under the same configuration): a
        decoder that keeps its batch full hands a finished row's place to the next prompt."""
        for name in ("free", "outside", "area", "counts", "n_rooms", "done", "door", "door_box"):
            getattr(self, name)[rows] = getattr(fresh, name)
        for i, r in enumerate(rows.tolist()):
            self.history[r] = fresh.history[i]
        _rows_of(self.path, rows, fresh.path)
        _rows_of(self.retry, rows, fresh.retry)

    def keep_rows(self, rows: torch.Tensor) -> "DecodeState":
        """The state of `rows` alone, in their order (a decoder whose queue is empty drops its
        finished rows so that its steps shrink with the work left)."""
        kept = rows_kept(self, rows)
        kept.path, kept.retry = rows_kept(self.path, rows), rows_kept(self.retry, rows)
        return kept

    def close_room(self, r: int, interior: torch.Tensor) -> None:
        """Row r's room is complete: its cells are taken and it joins the history."""
        self.free[r] &= ~interior
        t = int(self.path.room_type[r])
        self.counts[r, t] += 1
        self.history[r].append((interior, t, self.serial))
        self.serial += 1

    def drop_rooms(self, r: int, k: int) -> None:
        """Row r gives its last k closed rooms back: their cells are free again."""
        for _ in range(k):
            interior, t, _ = self.history[r].pop()
            self.free[r] |= interior
            self.counts[r, t] -= 1
            self.n_rooms[r] -= 1

    def rewind(self, r: int, rooms: int) -> int:
        """Row r back to before its last `rooms` rooms (the one being written counts): the room
        being written is dropped (and the tiling rules' tokens still to come for it), then the
        closed ones. Returns the closed rooms dropped."""
        in_room = bool(self.path.in_room[r])
        if in_room:
            self.path.leave(torch.tensor([r], device=self.free.device))
            self.retry.forced[r] = []
        self.drop_rooms(r, rooms - in_room)
        return rooms - in_room

    def point(self, r: int, j: int) -> int:
        """Where row r stands with its last j closed rooms dropped: the serial of the last room
        kept (-1: none), which names everything before it too."""
        hist = self.history[r]
        return hist[-j - 1][2] if j < len(hist) else -1


def advance(state: DecodeState, tok: torch.Tensor, close_interior: dict) -> list[int]:
    """Advance every row by its chosen token (PAD on finished rows). `close_interior`: the
    interior of each row whose room was found closable for this step (`masks.StepMasks`).
    Returns the rows whose room closed (their free cells changed)."""
    p = state.path
    is_coord, is_room = tk.is_coord(tok), tk.is_room_type(tok)
    ends_seg = (is_room | (tok == tk.EOS)) & p.in_room
    closed = ends_seg.nonzero().squeeze(1).tolist()
    for r in closed:
        state.close_room(r, close_interior[r])
    state.n_rooms += ends_seg.long()
    val = (tok - tk.COORD_BASE).clamp(0, N - 1)
    next_x = p.next_is_x()
    x_step, y_step = is_coord & next_x, is_coord & ~next_x
    p.pending_x = torch.where(x_step, val, p.pending_x)
    n_v = p.n_vertices
    first = y_step & (n_v == 0)
    later = y_step & (n_v > 0)
    moved = later & ((p.pending_x != p.prev_x) | (val != p.prev_y))   # a repeated vertex keeps the edges behind it
    p.first_x = torch.where(first, p.pending_x, p.first_x)
    p.first_y = torch.where(first, val, p.first_y)
    _trace_edges(p, later.nonzero().squeeze(1), val, state.tables.v)
    if first.any():
        fr = first.nonzero().squeeze(1)
        p.visited[fr, val[fr], p.pending_x[fr]] = True
    p.back2_x = torch.where(moved, p.back_x, torch.where(first, p.pending_x, p.back2_x))
    p.back2_y = torch.where(moved, p.back_y, torch.where(first, val, p.back2_y))
    p.back_x = torch.where(moved, p.prev_x, torch.where(first, p.pending_x, p.back_x))
    p.back_y = torch.where(moved, p.prev_y, torch.where(first, val, p.back_y))
    p.first_edge = torch.where(later & (n_v == 1), p.pending_x - p.first_x, p.first_edge)
    p.prev_x = torch.where(y_step, p.pending_x, p.prev_x)
    p.prev_y = torch.where(y_step, val, p.prev_y)
    p.n_coord = torch.where(is_coord, p.n_coord + 1, torch.where(is_room, 0, p.n_coord))
    p.room_type = torch.where(is_room, tok - tk.ROOM_BASE, p.room_type)
    if is_room.any():
        sr = is_room.nonzero().squeeze(1)
        p.visited[sr] = False
        p.winding[sr] = 0
    p.in_room = (p.in_room | is_room) & ~(tok == tk.EOS)
    state.done |= (tok == tk.EOS) | (tok == tk.PAD)
    return closed


def _trace_edges(p: RoomPath, rows: torch.Tensor, val: torch.Tensor, v: torch.Tensor) -> None:
    """The new edges of `rows` (previous vertex to (pending_x, val)): their lattice points, and
    for vertical edges their winding (+1 up, -1 down, on the cells left of the edge)."""
    if rows.numel() == 0:
        return
    nx, ny = p.pending_x[rows], val[rows]
    ox, oy = p.prev_x[rows], p.prev_y[rows]
    vertical = nx == ox
    lo_y, hi_y = torch.minimum(oy, ny), torch.maximum(oy, ny)
    lo_x, hi_x = torch.minimum(ox, nx), torch.maximum(ox, nx)
    vrows, hrows = vertical.nonzero().squeeze(1), (~vertical).nonzero().squeeze(1)
    # one marking for both kinds: a vertical edge's points are a row of the transposed grid
    for kind, grid, line, lo, hi in ((vrows, p.visited.transpose(1, 2), nx, lo_y, hi_y),
                                     (hrows, p.visited, ny, lo_x, hi_x)):
        if kind.numel():
            grid[rows[kind], line[kind]] |= between(lo, hi + 1, v)[kind]
    # the interior is the winding of the vertical edges alone (a horizontal edge crosses no row)
    for r, x, lo, hi, up in zip(rows[vrows].tolist(), nx[vrows].tolist(), lo_y[vrows].tolist(),
                                hi_y[vrows].tolist(), (ny[vrows] > oy[vrows]).tolist()):
        p.winding[r, lo:hi, :x] += 1 if up else -1      # the cells left of the edge
