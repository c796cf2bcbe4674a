"""Sources -> per-plan category maps (256 x 256 uint8 of RPLAN category ids).

Category ids: 0-12 rooms, 13 outside, 14 exterior wall, 15 front door, 16 interior wall,
17 interior door. The Tell2Design colour rendering cannot tell 13, 16 and 17 apart (all white);
its reader writes 13 for them, which the vectoriser treats as "not a room".
"""
from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np

from ergoshort.core.errors import UserError

OUTSIDE, EXTERIOR_WALL, FRONT_DOOR, INTERIOR_WALL, INTERIOR_DOOR = 13, 14, 15, 16, 17

# The Tell2Design rendering's colour for each RPLAN category (docs/formats.md lists the categories).
T2D_COLOURS = {
    (238, 232, 170): 0, (255, 165, 0): 1, (240, 128, 128): 2, (173, 216, 230): 3,
    (218, 112, 214): 4, (255, 215, 0): 7, (107, 142, 35): 9, (255, 255, 0): 10,
    (221, 160, 221): 11, (255, 0, 0): FRONT_DOOR, (0, 0, 0): EXTERIOR_WALL,
    (255, 255, 255): OUTSIDE,
}
_LUT_KEYS = np.array([(r << 16) | (g << 8) | b for r, g, b in T2D_COLOURS], dtype=np.int64)
_LUT_VALS = np.array(list(T2D_COLOURS.values()), dtype=np.uint8)
_ORDER = np.argsort(_LUT_KEYS)
_LUT_KEYS, _LUT_VALS = _LUT_KEYS[_ORDER], _LUT_VALS[_ORDER]


class SourceError(UserError, ValueError):
    """A source file that is not what its format says; names the file, pixel and value."""


def colour_to_categories(rgb: np.ndarray, name: str = "") -> np.ndarray:
    """Tell2Design RGB (H, W, 3) -> category map; an unknown colour is a SourceError."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise SourceError(f"{name}: expected an RGB image, got shape {rgb.shape}")
    key = (rgb[..., 0].astype(np.int64) << 16) | (rgb[..., 1].astype(np.int64) << 8) | rgb[..., 2]
    pos = np.clip(np.searchsorted(_LUT_KEYS, key), 0, len(_LUT_KEYS) - 1)
    bad = _LUT_KEYS[pos] != key
    if bad.any():
        y, x = map(int, np.argwhere(bad)[0])
        raise SourceError(f"{name}: pixel (x={x}, y={y}) has colour {tuple(int(v) for v in rgb[y, x])}, "
                          f"which the Tell2Design rendering does not define ({int(bad.sum())} such pixels)")
    return _LUT_VALS[pos]


def raw_to_categories(rgba: np.ndarray, name: str = "") -> np.ndarray:
    """Raw RPLAN 4-channel PNG -> its category channel (1), checked to hold only 0..17."""
    if rgba.ndim != 3 or rgba.shape[2] < 2:
        raise SourceError(f"{name}: expected a raw RPLAN 4-channel image, got shape {rgba.shape}")
    cat = rgba[..., 1]
    bad = cat > INTERIOR_DOOR
    if bad.any():
        y, x = map(int, np.argwhere(bad)[0])
        raise SourceError(f"{name}: pixel (x={x}, y={y}) has category {int(cat[y, x])}, RPLAN defines 0..17")
    return cat.astype(np.uint8)


def _decode_png(data: bytes, mode: str, name: str) -> np.ndarray:
    from PIL import Image
    try:
        with Image.open(io.BytesIO(data)) as im:
            return np.asarray(im.convert(mode))
    except Exception as e:  # PIL raises many types for broken files
        raise SourceError(f"{name}: not a readable PNG ({type(e).__name__}: {e})") from None


def _plan_id(name: str) -> str:
    return Path(name).stem


def unique_ids(items: list[str], root: str | Path | None = None) -> dict[str, str]:
    """Plan ids from member names: the file stem, or, where two members in different folders
    share a stem, the path below `root` without its suffix (so no two plans share an id).

    >>> unique_ids(["a/1.png", "b/1.png", "c/2.png"])
    {'a/1.png': 'a/1', 'b/1.png': 'b/1', 'c/2.png': '2'}
    """
    from collections import Counter
    stems = Counter(_plan_id(i) for i in items)
    out = {}
    for i in items:
        if stems[_plan_id(i)] == 1:
            out[i] = _plan_id(i)
        else:
            p = Path(i)
            if root is not None and p.is_relative_to(root):
                p = p.relative_to(root)
            out[i] = p.with_suffix("").as_posix()
    return out


def _sort_key(name: str):
    s = _plan_id(name)
    return (0, int(s), "") if s.isdigit() else (1, 0, s)


class Source:
    """A list of items (plan id, locator) and a way to load one as a category map; items are
    loaded lazily so that worker processes can each open the source themselves."""

    kind = "?"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._ids = None

    def items(self) -> list[str]:
        raise NotImplementedError

    def plan_id(self, item: str) -> str:
        if self._ids is None:
            self._ids = unique_ids(self.items(), self.path)
        return self._ids[item]

    def load(self, item: str) -> tuple[str, np.ndarray]:
        raise NotImplementedError

    def raw_bytes(self, item: str) -> bytes:  # for showing the source image beside the vector
        raise NotImplementedError

    def reopen(self) -> None:
        """Forget open handles (a forked worker must not share the parent's file offset)."""


class ColourZip(Source):
    kind = "tell2design-zip"

    def __init__(self, path):
        super().__init__(path)
        self._zip = None

    def _z(self):
        if self._zip is None:
            try:
                self._zip = zipfile.ZipFile(self.path)
            except (zipfile.BadZipFile, OSError) as e:
                raise SourceError(f"{self.path}: not a readable zip file ({e})") from None
        return self._zip

    def items(self):
        return sorted((n for n in self._z().namelist() if n.lower().endswith(".png")), key=_sort_key)

    def reopen(self):
        self._zip = None

    def raw_bytes(self, item):
        return self._z().read(item)

    def load(self, item):
        name = f"{self.path}:{item}"
        return self.plan_id(item), colour_to_categories(_decode_png(self.raw_bytes(item), "RGB", name), name)

    def __getstate__(self):
        return {"path": self.path, "_zip": None, "_ids": self._ids}


class ColourFolder(Source):
    kind = "tell2design-folder"

    def items(self):
        return sorted((str(p) for p in self.path.rglob("*.png")), key=_sort_key)

    def raw_bytes(self, item):
        return Path(item).read_bytes()

    def load(self, item):
        return self.plan_id(item), colour_to_categories(_decode_png(self.raw_bytes(item), "RGB", item), item)


class RawFolder(ColourFolder):
    kind = "rplan-raw-folder"

    def load(self, item):
        return self.plan_id(item), raw_to_categories(_decode_png(self.raw_bytes(item), "RGBA", item), item)


class Graph2PlanMat(Source):
    """Graph2Plan's data.mat: per plan `name`, `boundary` (rows x, y, dir, isNew; the first two
    rows are the front door), `rType` and `rBoundary` (one polygon per room). Rooms are painted
    into a category map in order, so the same vectoriser (and filters) apply."""
    kind = "graph2plan-mat"

    def __init__(self, path):
        super().__init__(path)
        self._data = None

    def _records(self):
        if self._data is None:
            from scipy.io import loadmat
            try:
                m = loadmat(self.path, squeeze_me=True, struct_as_record=False)
            except Exception as e:
                raise SourceError(f"{self.path}: not a readable MATLAB file ({type(e).__name__}: {e})") from None
            key = "data" if "data" in m else next((k for k in m if not k.startswith("__")), None)
            if key is None:
                raise SourceError(f"{self.path}: no struct array inside")
            self._data = np.atleast_1d(m[key])
        return self._data

    def items(self):
        return [str(i) for i in range(len(self._records()))]

    def raw_bytes(self, item):
        raise SourceError("Graph2Plan data has no source image")

    def load(self, item):
        rec = self._records()[int(item)]
        name = f"{self.path}[{item}]"
        pid = str(getattr(rec, "name", item)).replace(".png", "")
        try:
            return pid, rasterise_graph2plan(np.asarray(rec.boundary), np.atleast_1d(rec.rType),
                                             list(np.atleast_1d(rec.rBoundary)) if np.ndim(rec.rBoundary) else [rec.rBoundary], name)
        except AttributeError as e:
            raise SourceError(f"{name}: missing field ({e})") from None

    def __getstate__(self):
        return {"path": self.path, "_data": None, "_ids": None}


def rasterise_graph2plan(boundary, rtype, rboundary, name: str = "", size: int = 256) -> np.ndarray:
    """Paint a Graph2Plan record as a category map: rooms as filled pixel regions (vertices are
    pixel corners), a 1-pixel exterior wall ring around the interior, the door on that ring."""
    from matplotlib.path import Path as MplPath
    boundary = np.asarray(boundary, dtype=float)
    if boundary.ndim != 2 or boundary.shape[0] < 4 or boundary.shape[1] < 2:
        raise SourceError(f"{name}: boundary must be rows of (x, y, ...), got shape {boundary.shape}")
    if len(rtype) != len(rboundary):
        raise SourceError(f"{name}: {len(rtype)} room types but {len(rboundary)} room boundaries")
    cat = np.full((size, size), OUTSIDE, np.uint8)
    rr, cc = np.mgrid[0:size, 0:size]
    centres = np.stack([cc.ravel() + 0.5, rr.ravel() + 0.5], axis=1)

    def paint(poly):  # vertices are pixel corners: a pixel is in when its centre is
        return MplPath(np.asarray(poly, float)).contains_points(centres).reshape(size, size)

    inside = paint(boundary[:, :2])
    for t, poly in zip(rtype, rboundary):
        t = int(t)
        if not 0 <= t <= 12:
            raise SourceError(f"{name}: room type {t} is not an RPLAN room category (0..12)")
        poly = np.asarray(poly, dtype=float).reshape(-1, 2)
        cat[paint(poly) & inside] = t
    from scipy.ndimage import binary_dilation
    ring = binary_dilation(inside, structure=np.ones((3, 3), bool)) & ~inside
    cat[ring] = EXTERIOR_WALL
    # door: rows 0 and 1 of the boundary; mark ring pixels along that edge
    (x0, y0), (x1, y1) = boundary[0, :2], boundary[1, :2]
    door = np.zeros_like(inside)
    xa, xb, ya, yb = int(min(x0, x1)), int(max(x0, x1)), int(min(y0, y1)), int(max(y0, y1))
    if ya == yb:     # horizontal door: ring pixels just above or below the edge y = ya
        door[max(ya - 1, 0):ya + 1, xa:xb] = True
    else:            # vertical door: ring pixels just left or right of x = xa
        door[ya:yb, max(xa - 1, 0):xa + 1] = True
    cat[door & ring] = FRONT_DOOR
    return cat


def open_source(path: str | Path) -> Source:
    """Pick the reader from what is at `path`: a .zip of colour PNGs, a .mat, or a folder of
    PNGs (raw RPLAN when they have 4 channels, colour renderings otherwise)."""
    p = Path(path)
    if not p.exists():
        raise SourceError(f"{p}: no such file or folder. Point --source (or ERGOSHORT_RPLAN) at the "
                          "Tell2Design colour zip, a raw RPLAN PNG folder or Graph2Plan's data.mat")
    if p.is_file() and p.suffix.lower() == ".zip":
        return ColourZip(p)
    if p.is_file() and p.suffix.lower() == ".mat":
        return Graph2PlanMat(p)
    if p.is_dir():
        pngs = sorted(p.rglob("*.png"))
        if not pngs:
            raise SourceError(f"{p}: folder holds no PNG files")
        from PIL import Image
        raw, colour = None, None       # every file's header: a folder must be one kind
        for f in pngs:
            try:
                with Image.open(f) as im:
                    mode = im.mode
            except Exception as e:
                raise SourceError(f"{f}: not a readable PNG ({type(e).__name__})") from None
            if mode == "RGBA":
                raw = raw or f
            else:
                colour = colour or f
            if raw and colour:
                raise SourceError(f"{p}: mixes raw RPLAN PNGs (4 channels, e.g. {raw.name}) and colour renderings "
                                  f"(e.g. {colour.name}); point --source at one kind")
        return RawFolder(p) if raw else ColourFolder(p)
    raise SourceError(f"{p}: unknown source type (expected a .zip, a .mat or a folder of PNGs)")
