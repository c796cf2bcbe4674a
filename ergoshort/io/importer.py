"""Outlines in from the tools architects use: DXF, GeoJSON, SVG and IFC.

Each reader returns an `fitting.Outline`: the boundary ring in the file's own units with y up,
the front door's points where the file has one, and the unit. `read_outline` picks the reader by
suffix; `fitting.fit` then puts the outline on the model's grid. What each format may hold and
how the boundary and the door are found is in docs/import.md. DXF needs `ezdxf` and IFC
`ifcopenshell` (the `export` extra).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

from .export import UNITS_M, ExportError, _need
from .fitting import Outline, OutlineError, point

BOUNDARY_NAMES = re.compile(r"boundary|outline|footprint|umriss|contour", re.I)
# door and front door in English, German, French, Spanish, Italian and Dutch (a part of the name)
DOOR_NAMES = re.compile(r"door|entr|t(ü|ue|u)r\b|porte|puerta|porta|deur|eingang|ingang|ingresso", re.I)
FRONT_NAMES = re.compile(r"front|entr|main|haust(ü|ue|u)r|eingang|wohnungst|principal|ingresso|voordeur|ingang", re.I)
# a door named like this is one between rooms (the project's exports write them): not the front door
INTERIOR_NAMES = re.compile(r"interior|internal|inner", re.I)


def _front_door_name(text: str) -> bool:
    """A name that may be the front door's: like a door, not like an interior one."""
    return bool(DOOR_NAMES.search(text)) and not INTERIOR_NAMES.search(text)


SUFFIXES = {".dxf": "dxf", ".geojson": "geojson", ".json": "geojson", ".svg": "svg", ".ifc": "ifc"}
MAX_FILE_BYTES = 64 << 20        # an apartment outline is kB; a larger file is not one
MAX_BLOCK_ENTITIES = 10_000      # a door block draws tens; nested inserts multiply without bound
# what a parser of a malformed file raises from inside its own code (a value of the wrong type)
MALFORMED = (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError)


def read_outline(path, layer: str | None = None, scale: float | None = None) -> Outline:
    """The outline of a DXF, GeoJSON, SVG or IFC file (by suffix). `layer` chooses the boundary
    where the file has several (a DXF layer, a GeoJSON feature id or name, an SVG element id, an
    IFC storey name); `scale` is metres per SVG user unit."""
    path = Path(path)
    fmt = SUFFIXES.get(path.suffix.lower())
    if fmt is None:
        raise OutlineError(f"{path}: unknown outline format {path.suffix or '(no suffix)'!r}: use "
                           ".dxf, .geojson, .svg or .ifc")
    if not path.is_file():
        raise OutlineError(f"{path}: no such file")
    if path.stat().st_size > MAX_FILE_BYTES:
        raise OutlineError(f"{path}: {path.stat().st_size >> 20} MiB is too large for an outline "
                           f"(at most {MAX_FILE_BYTES >> 20} MiB)")
    if scale is not None and fmt != "svg":
        raise OutlineError(f"{path}: --scale is for SVG's user units; a {fmt.upper()} file says its own units")
    try:
        reader = READERS[fmt]
        return reader(path, layer, scale) if fmt == "svg" else reader(path, layer)
    except ExportError as e:
        raise OutlineError(str(e).replace("export needs", "import needs")) from None
    except OutlineError as e:
        raise OutlineError(f"{path}: {e}") from None


def _one(items, what: str, how: str):
    if len(items) == 1:
        return items[0]
    if not items:
        raise OutlineError(f"no {what} found; {how}")
    raise OutlineError(f"{len(items)} {what}s found (a second polygon or a hole?); {how}")


def _unit_for(metres: float) -> str:
    return next((name for name, m in UNITS_M.items() if math.isclose(m, metres, rel_tol=1e-9)), f"{metres:g} m")


def _door_along(ring, centre, width):
    """A door given by its centre and width (an IfcDoor) as two points along the nearest edge."""
    best = None
    for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]):
        dx, dy = x1 - x0, y1 - y0
        length = math.hypot(dx, dy)
        if length == 0:
            continue
        t = max(0.0, min(length, ((centre[0] - x0) * dx + (centre[1] - y0) * dy) / length))
        px, py = x0 + dx * t / length, y0 + dy * t / length
        d = math.hypot(centre[0] - px, centre[1] - py)
        if best is None or d < best[0]:
            best = (d, px, py, dx / length, dy / length)
    _, px, py, ux, uy = best
    h = width / 2
    return ((px - ux * h, py - uy * h), (px + ux * h, py + uy * h))


# --- DXF ---------------------------------------------------------------------------------------

DXF_UNIT_CODES = {6: "m", 5: "cm", 4: "mm", 1: "in", 2: "ft"}     # $INSUNITS (AutoCAD DXF reference)


def read_dxf(path, layer=None) -> Outline:
    """A closed LWPOLYLINE / POLYLINE (on `layer`, else on a layer named like BOUNDARY, else the
    only one); the door as a LINE or a block INSERT on a layer named like DOOR."""
    ezdxf = _need("ezdxf", "DXF")
    import logging
    logging.getLogger("ezdxf").addHandler(logging.NullHandler())   # its notes on the file are not our error line
    try:
        doc = ezdxf.readfile(str(path))
        msp = doc.modelspace()
    except (OSError, ezdxf.DXFError, *MALFORMED) as e:      # ezdxf parses values as it reads
        raise OutlineError(f"not a readable DXF file ({type(e).__name__}: {e})") from None
    rings = [(e.dxf.layer, ring) for e in msp.query("LWPOLYLINE POLYLINE") if (ring := _dxf_ring(e)) is not None]
    layers = sorted({name for name, _ in rings})
    if layer is not None:
        chosen = [r for name, r in rings if name.lower() == layer.lower()]
        how = f"the layers with closed polylines are {', '.join(layers) or 'none'}"
        ring = _one(chosen, f"closed polyline on layer {layer!r}", how)
    else:
        named = [r for name, r in rings if BOUNDARY_NAMES.search(name)]
        ring = _one(named or [r for _, r in rings], "closed polyline" + (" on a BOUNDARY layer" if named else ""),
                    f"choose one with --layer (layers: {', '.join(layers) or 'none'})")
    code = doc.header.get("$INSUNITS", 0)
    code = code if isinstance(code, int) else -1
    notes = []
    if code == 0:
        unit = "m"
        notes.append("no $INSUNITS: metres assumed")
    elif code in DXF_UNIT_CODES:
        unit = DXF_UNIT_CODES[code]
    else:
        raise OutlineError(f"$INSUNITS {code} is not a unit for a floor plan (use m, cm, mm, in or ft)")
    door, problem = _door_or_problem(lambda: _dxf_door(msp))
    return Outline(tuple(ring), door, unit, UNITS_M[unit], f"DXF ({len(ring)} vertices)", tuple(notes), problem)


def _dxf_ring(e):
    """The polyline's vertices if it is closed (flagged, or ending where it starts); arcs refused."""
    if e.dxftype() == "LWPOLYLINE":
        pts = [(x, y, b) for x, y, b in e.get_points("xyb")]
        closed = e.closed
    else:
        if e.is_poly_face_mesh or e.is_polygon_mesh:
            return None
        pts = [(v.dxf.location[0], v.dxf.location[1], v.dxf.bulge) for v in e.vertices]
        closed = e.is_closed
    if len(pts) < 2:
        return None
    if not closed and (pts[0][0], pts[0][1]) != (pts[-1][0], pts[-1][1]):
        return None
    if any(b for *_, b in (pts if closed else pts[:-1])):
        raise OutlineError(f"the polyline on layer {e.dxf.layer!r} has an arc (a bulge): straight edges only")
    return [(x, y) for x, y, _ in pts]


def _door_or_problem(read):
    """(door points, None) from `read()`, or (None, why not) where the file's door cannot be
    read (several candidates, a malformed one): the outline is still read, and the problem is
    said only where no door is given by hand (`Outline.door_problem`)."""
    try:
        return read(), None
    except OutlineError as e:
        return None, str(e)


def _dxf_door(msp):
    lines = [e for e in msp.query("LINE") if _front_door_name(e.dxf.layer)]
    inserts = [e for e in msp.query("INSERT") if _front_door_name(e.dxf.layer) or _front_door_name(e.dxf.name)]
    found = len(lines) + len(inserts)
    if found == 0:
        return None
    if found > 1:
        raise OutlineError(f"{found} doors found on DOOR layers: keep the front door, or give --door EDGE:OFFSET")
    if lines:
        return ((lines[0].dxf.start[0], lines[0].dxf.start[1]), (lines[0].dxf.end[0], lines[0].dxf.end[1]))
    from ezdxf import bbox
    box = bbox.extents(_block_entities(inserts[0]))
    if not box.has_data:
        raise OutlineError(f"the door block {inserts[0].dxf.name!r} draws nothing")
    (x0, y0, _), (x1, y1, _) = box.extmin, box.extmax
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _block_entities(insert, depth: int = 0, seen=None, name=None) -> list:
    """What a block insert draws, nested inserts expanded, at most MAX_BLOCK_ENTITIES of them."""
    seen, name = [0] if seen is None else seen, name or insert.dxf.name
    if depth > 8:
        raise OutlineError(f"the door block {name!r} nests blocks more than 8 deep")
    out = []
    for e in insert.virtual_entities():
        seen[0] += 1
        if seen[0] > MAX_BLOCK_ENTITIES:
            raise OutlineError(f"the door block {name!r} draws over {MAX_BLOCK_ENTITIES} entities "
                               "(nested inserts): a door is a few lines")
        if e.dxftype() == "INSERT":
            out += _block_entities(e, depth + 1, seen, name)
        else:
            out.append(e)
    return out


# --- GeoJSON -----------------------------------------------------------------------------------

def read_geojson(path, layer=None) -> Outline:
    """A Polygon (or a one-part MultiPolygon): the feature named `layer`, else the one whose
    kind or name says boundary, else the only one; the door as a LineString feature."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise OutlineError(f"not a readable GeoJSON file ({e})") from None
    feats = _features(data)
    polys = [f for f in feats if _geometry(f).get("type") in ("Polygon", "MultiPolygon")]
    if layer is not None:
        polys = [f for f in polys if layer in (str(f.get("id")), *map(str, _names(f)))]
        how = "--layer matches a feature's id, or its properties' kind, name or layer"
    else:
        named = [f for f in polys if any(BOUNDARY_NAMES.search(str(n)) for n in _names(f))]
        polys = named or polys
        how = "choose one with --layer (a feature's id or name)"
    feat = _one(polys, "polygon feature", how)
    ring = _geojson_ring(_geometry(feat))
    crs = json.dumps(data.get("crs", "")) if isinstance(data, dict) else ""
    if "CRS84" in crs or "4326" in crs or _looks_like_degrees(ring):
        raise OutlineError("the coordinates are longitude and latitude (WGS 84): reproject to a metric CRS "
                           "(a UTM zone or a national grid) first")
    door, problem = _door_or_problem(lambda: _geojson_door(feats))
    unit = data.get("units", "m") if isinstance(data, dict) else "m"
    if not isinstance(unit, str) or unit not in UNITS_M:
        raise OutlineError(f"units {str(unit)[:40]!r}: use m, cm, mm, in or ft")
    source_crs = json.dumps(data["crs"]) if isinstance(data, dict) and isinstance(data.get("crs"), dict) else None
    return Outline(tuple(ring), door, unit, UNITS_M[unit], f"GeoJSON feature {feat.get('id', '')!s}".rstrip(),
                   door_problem=problem, crs=source_crs)


def _geojson_door(feats):
    """The door LineString feature's points: the one named like door, else the only LineString
    (interior doors aside); None: none."""
    lines = [f for f in feats if _geometry(f).get("type") == "LineString"
             and not any(INTERIOR_NAMES.search(str(n)) for n in _names(f))]
    doors = [f for f in lines if any(DOOR_NAMES.search(str(n)) for n in _names(f))] or lines
    if len(doors) > 1:
        raise OutlineError(f"{len(doors)} LineString features could be the door: mark one with properties "
                          "kind 'door', or give --door EDGE:OFFSET")
    return _door_points(_geometry(doors[0]).get("coordinates")) if doors else None


def _features(data):
    if not isinstance(data, dict):
        raise OutlineError("a GeoJSON file holds an object (a FeatureCollection, a Feature or a geometry)")
    if data.get("type") == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise OutlineError("the FeatureCollection has no 'features' list")
        return [f for f in feats if isinstance(f, dict)]
    if data.get("type") == "Feature":
        return [data]
    return [{"type": "Feature", "geometry": data, "properties": {}}]


def _geometry(feat) -> dict:
    """A feature's geometry object; a geometry of the wrong type is no geometry."""
    geom = feat.get("geometry")
    return geom if isinstance(geom, dict) else {}


def _names(feat):
    props = feat.get("properties")
    props = props if isinstance(props, dict) else {}
    return [props[k] for k in ("kind", "name", "layer") if k in props] + [feat.get("id", "")]


def _door_points(coords):
    """A door LineString's points as read (`fitting.point` checks each), at least two."""
    if not isinstance(coords, list) or len(coords) < 2:
        raise OutlineError("the door LineString's coordinates are not a list of at least 2 [x, y] points")
    return tuple(tuple(p) if isinstance(p, list) else p for p in coords)


def _geojson_ring(geom):
    coords = geom.get("coordinates")
    if not isinstance(coords, list):
        raise OutlineError("the polygon has no coordinates list")
    if geom["type"] == "MultiPolygon":
        if len(coords) != 1:
            raise OutlineError(f"the MultiPolygon has {len(coords)} polygons: an apartment is one")
        coords = coords[0]
    if not isinstance(coords, list) or not coords:
        raise OutlineError("the polygon has no rings")
    if len(coords) != 1:
        raise OutlineError(f"the polygon has {len(coords) - 1} hole(s): an outline without holes is needed")
    if not isinstance(coords[0], list):
        raise OutlineError("the polygon's coordinates are not a list of [x, y] points")
    return [point(p, "the polygon") for p in coords[0]]


def _looks_like_degrees(ring):
    xs, ys = [x for x, _ in ring], [y for _, y in ring]
    return (all(abs(x) <= 180 for x in xs) and all(abs(y) <= 90 for y in ys)
            and max(xs) - min(xs) < 0.01 and max(ys) - min(ys) < 0.01 and max(map(abs, xs + ys)) > 1)


# --- SVG ---------------------------------------------------------------------------------------

SVG_NS = "{http://www.w3.org/2000/svg}"


def read_svg(path, layer=None, scale=None) -> Outline:
    """A <polygon>, <rect> or straight <path>: the one with id `layer`, else id or class
    'boundary', else the only one; the door as a <line> with id or class 'door'. User units are
    metres in the project's own SVGs (data-units); any other SVG needs `scale`."""
    import xml.etree.ElementTree as ET
    try:
        root = ET.parse(str(path)).getroot()
    except (OSError, ET.ParseError) as e:
        raise OutlineError(f"not a readable SVG file ({e})") from None
    parents = {c: p for p in root.iter() for c in p}
    shapes = [el for el in root.iter() if _tag(el) in ("polygon", "rect", "path") and el.get("class") != "room"]
    if layer is not None:
        shapes = [el for el in shapes if el.get("id") == layer]
        how = "--layer is an element's id"
    else:
        shapes = [el for el in shapes if BOUNDARY_NAMES.search(f"{el.get('id', '')} {el.get('class', '')}")] or shapes
        how = "choose one with --layer (an element's id)"
    el = _one(shapes, "polygon, rect or path", how)
    transform = _transform_of(el, parents)
    ring = [_apply(transform, p) for p in _svg_points(el)]
    door, problem = _door_or_problem(lambda: _svg_door(root, parents))
    unit, unit_m = _svg_unit(root, scale)
    flip = lambda p: (p[0], -p[1])  # noqa: E731  SVG's y runs down
    return Outline(tuple(map(flip, ring)), tuple(map(flip, door)) if door else None, unit, unit_m,
                   f"SVG <{_tag(el)}" + (f" id={el.get('id')!r}" if el.get("id") else "") + ">",
                   door_problem=problem)


def _svg_door(root, parents):
    """The door <line> or <polyline> (id or class like door, not like interior)'s points, its
    transforms applied; None: none."""
    doors = [d for d in root.iter() if _tag(d) in ("line", "polyline")
             and _front_door_name(f"{d.get('id', '')} {d.get('class', '')}")]
    if len(doors) > 1:
        raise OutlineError(f"{len(doors)} door lines: keep one with id 'door', or give --door EDGE:OFFSET")
    if not doors:
        return None
    d = doors[0]
    pts = (((_num(d, "x1"), _num(d, "y1")), (_num(d, "x2"), _num(d, "y2"))) if _tag(d) == "line"
           else _pairs(d.get("points", "")))
    return tuple(_apply(_transform_of(d, parents), p) for p in pts)


def _svg_unit(root, scale):
    own = root.get("data-units")
    if scale is not None:
        if not (math.isfinite(scale) and scale > 0):
            raise OutlineError(f"--scale must be a positive number of metres per user unit, got {scale}")
        return _unit_for(scale), scale
    if own in UNITS_M:
        return own, UNITS_M[own]
    raise OutlineError("an SVG's user units have no size of their own: give --scale, the metres per user unit "
                       "(e.g. 0.01 for a drawing in centimetres)")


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


# --- IFC ---------------------------------------------------------------------------------------

def read_ifc(path, layer=None) -> Outline:
    """The storey's FootPrint curve (the project's own IFC), else the union of its IfcSpaces seen
    from above; the IfcDoor (with a name like 'front' or 'entrance' where there are several)."""
    ifcopenshell = _need("ifcopenshell", "IFC")
    import ifcopenshell.util.placement as placement
    import ifcopenshell.util.unit as units
    try:
        model = ifcopenshell.open(str(path))
    except (OSError, RuntimeError, ifcopenshell.Error) as e:
        raise OutlineError(f"not a readable IFC file ({e})") from None
    storeys = model.by_type("IfcBuildingStorey")
    if layer is not None:
        storeys = [s for s in storeys if (s.Name or "") == layer]
    storey = _one(storeys, "building storey" if layer is None else f"storey named {layer!r}",
                  "choose one with --layer (a storey's name)")
    unit_m = _ifc_read(lambda: float(units.calculate_unit_scale(model)), "the project's units (IfcUnitAssignment)")
    ring, how = _ifc_read(lambda: _ifc_footprint(storey, placement), f"storey {storey.Name or ''!s}: the FootPrint")
    if ring is None:
        ring, how = _ifc_spaces(model, storey), "the union of its IfcSpaces"
    door, problem = _door_or_problem(lambda: _ifc_door(model, storey, ring, placement, unit_m))
    unit = _unit_for(unit_m)
    return Outline(tuple(ring), door, unit, unit_m,
                   f"IFC storey {storey.Name or ''!s} ({how})".replace("  ", " "), door_problem=problem)


def _ifc_door(model, storey, ring, placement, unit_m: float):
    """The storey's front IfcDoor (the model's, where none is in a storey; interior ones aside;
    one named like front door or entrance, `FRONT_NAMES`, where there are several) as two points
    along the ring's nearest edge; None: none."""
    import ifcopenshell.util.element as element
    name = lambda d: f"{d.Name or ''} {d.ObjectType or ''}"          # noqa: E731
    doors = [d for d in model.by_type("IfcDoor") if not INTERIOR_NAMES.search(name(d))]
    where = [_ifc_read(lambda: element.get_container(d), f"IfcDoor {d.GlobalId}: its storey") for d in doors]
    doors = [d for d, w in zip(doors, where) if w == storey] or [d for d, w in zip(doors, where) if w is None]
    doors = [d for d in doors if FRONT_NAMES.search(name(d))] or doors
    if len(doors) > 1:
        raise OutlineError(f"{len(doors)} IfcDoors: name the front door 'front door', or give --door EDGE:OFFSET")
    if not doors:
        return None
    name = doors[0].Name or doors[0].GlobalId
    at = _ifc_read(lambda: placement.get_local_placement(doors[0].ObjectPlacement)[:2, 3],
                   f"IfcDoor {name!s}: the placement")
    width = doors[0].OverallWidth
    if width is None:
        width = MIN_WIDTH_FALLBACK_M / unit_m
    elif not (isinstance(width, (int, float)) and math.isfinite(width) and width > 0):
        raise OutlineError(f"IfcDoor {name!s}: OverallWidth {width!r} is not a door's width (a positive "
                          "length); give --door EDGE:OFFSET:WIDTH")
    return _door_along(ring, (float(at[0]), float(at[1])), float(width))


MIN_WIDTH_FALLBACK_M = 0.9      # an IfcDoor without OverallWidth: a common front-door width


def _ifc_footprint(storey, placement):
    rep = storey.Representation
    for r in (rep.Representations if rep else ()):
        if r.RepresentationIdentifier == "FootPrint":
            for item in r.Items:
                if item.is_a("IfcPolyline"):
                    m = placement.get_local_placement(storey.ObjectPlacement) if storey.ObjectPlacement else None
                    pts = [point(p.Coordinates, "the FootPrint") for p in item.Points]
                    if m is not None:
                        pts = [(m[0, 0] * x + m[0, 1] * y + m[0, 3], m[1, 0] * x + m[1, 1] * y + m[1, 3]) for x, y in pts]
                    return [(float(x), float(y)) for x, y in pts], "its FootPrint"
    return None, ""


def _ifc_read(read, what: str):
    """`read()`, with what a malformed entity makes ifcopenshell's helpers raise (a missing or
    wrong-typed reference, a point of one coordinate) as one line naming `what`."""
    try:
        return read()
    except MALFORMED as e:
        raise OutlineError(f"{what} is malformed ({type(e).__name__}: {e})") from None


def _ifc_spaces(model, storey):
    import ifcopenshell.geom
    import ifcopenshell.util.element as element
    from shapely.geometry import Polygon
    from shapely.ops import unary_union
    spaces = [s for s in model.by_type("IfcSpace") if element.get_container(s) == storey
              or element.get_aggregate(s) == storey]
    if not spaces:
        raise OutlineError(f"storey {storey.Name!r} has no FootPrint and no IfcSpaces")
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    tris = []
    for s in spaces:
        try:
            g = ifcopenshell.geom.create_shape(settings, s).geometry
        except RuntimeError:
            raise OutlineError(f"space {s.Name!r} has no geometry ifcopenshell can read") from None
        v, f = g.verts, g.faces
        for i in range(0, len(f), 3):
            tri = [(v[3 * f[i + k]], v[3 * f[i + k] + 1]) for k in range(3)]
            p = Polygon(tri)
            if p.area > 0:
                tris.append(p)
    shape = unary_union(tris).buffer(0)
    if shape.geom_type != "Polygon":
        raise OutlineError(f"the spaces of storey {storey.Name!r} form {len(shape.geoms)} separate polygons")
    if shape.interiors:
        raise OutlineError(f"the spaces of storey {storey.Name!r} enclose {len(shape.interiors)} hole(s)")
    return [tuple(p) for p in shape.simplify(1e-6 * max(shape.bounds[2] - shape.bounds[0], 1)).exterior.coords[:-1]]


READERS = {"dxf": read_dxf, "geojson": read_geojson, "svg": read_svg, "ifc": read_ifc}
