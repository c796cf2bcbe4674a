"""The geometry an SVG draws: its elements' tags and numbers, points lists, paths (strictly
straight for an outline; tolerantly, curves as chords, for line work and door swings), and the
transforms of an element and its groups."""
from __future__ import annotations

import math
import re

from .fitting import OutlineError

SVG_NS = "{http://www.w3.org/2000/svg}"
SHAPES = ("polygon", "rect", "path")     # the elements an outline can be


def _tag(el):
    return el.tag.replace(SVG_NS, "") if isinstance(el.tag, str) else ""


def _num(el, key):
    try:
        return float(el.get(key, "0"))
    except ValueError:
        raise OutlineError(f"<{_tag(el)}> has {key}={el.get(key)!r}, not a number in user units") from None


SVG_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _pairs(text):
    """A points list: numbers separated by commas and white space, and nothing else (an SVG
    renderer stops drawing at the first thing that is not a number)."""
    words = [w for w in re.split(r"[\s,]+", text.strip()) if w]
    bad = next((w for w in words if not SVG_NUMBER.fullmatch(w)), None)
    if bad is not None:
        raise OutlineError(f"a points list has {bad[:20]!r}, not a number in user units")
    nums = [float(w) for w in words]
    if len(nums) % 2:
        raise OutlineError("a points list has an odd count of numbers")
    return list(zip(nums[::2], nums[1::2]))


def _svg_points(el):
    tag = _tag(el)
    if tag == "polygon":
        return _pairs(el.get("points", ""))
    if tag == "rect":
        x, y, w, h = (_num(el, k) for k in ("x", "y", "width", "height"))
        if not (w > 0 and h > 0):
            raise OutlineError(f"<rect> has width {w:g} and height {h:g}; both must be positive (SVG draws no rect otherwise)")
        return [(x, y), (x + w, y), (x + w, y + h), (x, y + h)]
    return _path_points(el.get("d", ""))


def _path_points(d):
    """The vertices of a path of straight segments (M, L, H, V, Z and their relative forms)."""
    tokens = re.findall(r"[A-Za-z]|" + SVG_NUMBER.pattern, d)
    pts, x, y, cmd, i, closed = [], 0.0, 0.0, None, 0, False
    while i < len(tokens):
        if tokens[i].isalpha():
            cmd, i = tokens[i], i + 1
            if cmd in "Zz":
                closed = True
                continue
            if cmd not in "MmLlHhVv":
                raise OutlineError(f"the path has a curve or arc ({cmd!r}): straight segments only")
            if cmd in "Mm" and pts:
                raise OutlineError("the path has more than one subpath (a second polygon or a hole)")
            continue
        if closed or cmd is None:
            raise OutlineError("the path goes on after it closes (a second polygon or a hole)")
        rel = cmd.islower()
        if cmd in "Hh":
            x, i = (x if rel else 0) + float(tokens[i]), i + 1
        elif cmd in "Vv":
            y, i = (y if rel else 0) + float(tokens[i]), i + 1
        else:
            if i + 1 >= len(tokens) or tokens[i + 1].isalpha():
                raise OutlineError(f"the path's {cmd!r} command has an x without its y")
            dx, dy = float(tokens[i]), float(tokens[i + 1])
            x, y, i = (x + dx, y + dy, i + 2) if rel else (dx, dy, i + 2)
            cmd = {"M": "L", "m": "l"}.get(cmd, cmd)
        pts.append((x, y))
    return pts


ARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}


def _walk(d):
    """Any path read tolerantly: (subpaths as point lists, each curve replaced by its chord;
    arcs as (rx, ry, chord length)). For the outer face and the scale, not for an outline."""
    tokens = re.findall(r"[A-Za-z]|" + SVG_NUMBER.pattern, d)
    subpaths, arcs, cur, x, y, i, cmd = [], [], [], 0.0, 0.0, 0, None
    while i < len(tokens):
        if tokens[i].isalpha():
            cmd, i = tokens[i], i + 1
            if cmd.upper() not in ARGS:
                return subpaths, arcs
            if cmd in "Zz":
                if cur:
                    subpaths.append(cur)
                    x, y = cur[0]
                cur = []
            continue
        n = ARGS.get((cmd or "").upper(), 0)
        if not n or i + n > len(tokens) or any(t.isalpha() for t in tokens[i:i + n]):
            return subpaths, arcs
        v, i, rel = [float(t) for t in tokens[i:i + n]], i + n, cmd.islower()
        if cmd in "Mm" and cur:
            subpaths.append(cur)
            cur = []
        if cmd in "Hh":
            x = (x if rel else 0) + v[0]
        elif cmd in "Vv":
            y = (y if rel else 0) + v[0]
        else:
            nx, ny = (x + v[-2], y + v[-1]) if rel else (v[-2], v[-1])
            if cmd in "Aa":
                arcs.append((abs(v[0]), abs(v[1]), math.hypot(nx - x, ny - y)))
            x, y = nx, ny
            cmd = {"M": "L", "m": "l"}.get(cmd, cmd)
        cur.append((x, y))
    if cur:
        subpaths.append(cur)
    return subpaths, arcs


def _transform_of(el, parents):
    """The element's transform composed with its ancestors' (matrix, translate, scale, rotate)."""
    m = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
    node = el
    while node is not None:              # a list applies right to left; a parent's applies after
        local = (1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
        for name, args in re.findall(r"(\w+)\s*\(([^)]*)\)", node.get("transform", "")):
            local = _compose(local, _svg_matrix(name, [_transform_number(v, name) for v in
                                                       re.split(r"[\s,]+", args.strip()) if v]))
        m = _compose(local, m)
        node = parents.get(node)
    return m


def _transform_number(text: str, name: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not math.isfinite(v):
        raise OutlineError(f"transform {name}(...) has {text[:20]!r}, not a finite number")
    return v


def _svg_matrix(name, v):
    if name == "matrix" and len(v) == 6:
        return tuple(v)
    if name == "translate" and len(v) in (1, 2):
        return (1.0, 0.0, 0.0, 1.0, v[0], v[1] if len(v) == 2 else 0.0)
    if name == "scale" and len(v) in (1, 2):
        return (v[0], 0.0, 0.0, v[-1], 0.0, 0.0)
    if name == "rotate" and len(v) in (1, 3):
        c, s = math.cos(math.radians(v[0])), math.sin(math.radians(v[0]))
        cx, cy = (v[1], v[2]) if len(v) == 3 else (0.0, 0.0)
        return (c, s, -s, c, cx - c * cx + s * cy, cy - s * cx - c * cy)
    raise OutlineError(f"transform {name}({', '.join(map(str, v))}) is not supported: flatten it first")


def _compose(outer, inner):
    a, b, c, d, e, f = outer
    A, B, C, D, E, F = inner
    return (a * A + c * B, b * A + d * B, a * C + c * D, b * C + d * D, a * E + c * F + e, b * E + d * F + f)


def _apply(m, p):
    a, b, c, d, e, f = m
    return (a * p[0] + c * p[1] + e, b * p[0] + d * p[1] + f)
