"""GeoJSON outlines: a Polygon feature (IMDF units too); the door as a LineString (an IMDF opening)."""
from __future__ import annotations

import json
from pathlib import Path

from .candidates import Candidate, choose, distinct, joined_rooms, polygon_m
from .export import UNITS_M
from .fitting import Outline, OutlineError, SeveralDoors, point
from .geodesy import local_frame, looks_geographic, to_metres
from .reading import BOUNDARY_NAMES, DOOR_NAMES, INTERIOR_NAMES, _door_or_problem

MAX_JOINED = 500        # polygons joined into flats at most (a unit file); a district's buildings are not joined
GEOGRAPHIC_CRS = ("CRS84", "4326", "4979")      # OGC CRS84 and EPSG:4326 / 4979: longitude and latitude


def _load(path):
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise OutlineError(f"not a readable GeoJSON file ({e})") from None
    return data, _features(data)


def _polygon_candidates(feats) -> list[Candidate]:
    """Each Polygon feature (a ring that cannot be an outline keeps its reason in `note`)."""
    out = []
    for f in feats:
        if _geometry(f).get("type") not in ("Polygon", "MultiPolygon"):
            continue
        names = [str(n) for n in _names(f)]
        try:
            ring, note = tuple(_geojson_ring(_geometry(f))), ""
        except OutlineError as e:
            ring, note = (), f"error: {e}"
        out.append(Candidate(f"feature {f.get('id', '')!s}".rstrip(), names[0] if names else "", ring,
                             marked=any(BOUNDARY_NAMES.search(n) for n in names), note=note))
    return out


def _geo_frame(data, cands):
    """The tangent-plane frame where the coordinates are longitude and latitude, else None."""
    crs = json.dumps(data.get("crs", "")) if isinstance(data, dict) else ""
    points = [p for c in cands for p in c.ring]
    if points and (any(code in crs for code in GEOGRAPHIC_CRS) or ("crs" not in data and looks_geographic(points))):
        return local_frame(points)
    return None


def _projected(cands, geo):
    if geo is None:
        return cands
    from dataclasses import replace
    return [replace(c, ring=tuple(to_metres(geo, p) for p in (c.raw or c.ring)), raw=c.raw or c.ring) for c in cands]


def _unit(data, geo):
    if geo is not None:
        return "m", 1.0
    unit = data.get("units", "m") if isinstance(data, dict) else "m"
    if not isinstance(unit, str) or unit not in UNITS_M:
        raise OutlineError(f"units {str(unit)[:40]!r}: use m, cm, mm, in or ft")
    return unit, UNITS_M[unit]


def _all_candidates(data, feats):
    """The polygon features, then groups of them joined across walls (rooms of a flat, an IMDF
    unit file), in metres where the file is in degrees; the frame; the unit."""
    raw = _polygon_candidates(feats)
    geo = _geo_frame(data, raw)
    cands = _projected(raw, geo)
    unit, unit_m = _unit(data, geo)
    rooms = [polygon_m(c, unit_m) for c in cands if len(c.ring) >= 3]
    if 1 < len(rooms) <= MAX_JOINED:
        cands += joined_rooms(rooms, unit_m, "features joined across walls", "polygons")
    return distinct(cands, 0.05 / unit_m), geo, unit, unit_m, raw


def candidates(path, scale=None):
    data, feats = _load(path)
    cands, _, _, unit_m, _ = _all_candidates(data, feats)
    return cands, unit_m


def read(path, layer=None, scale=None, pick=None) -> Outline:
    """A Polygon (or a one-part MultiPolygon) feature, or polygons joined: the one picked or
    named (--layer: an id, kind, name or layer), else the one named like boundary, else the only
    one of a flat's size; the door as a LineString feature on it. Longitude and latitude are
    turned into metres on the tangent plane, and the plans written back in degrees."""
    data, feats = _load(path)
    cands, geo, unit, unit_m, _ = _all_candidates(data, feats)
    if not cands:
        raise OutlineError("no polygon feature found")
    index, c = choose(cands, "polygon feature", unit_m, layer, pick)
    if c.note.startswith("error: "):
        raise OutlineError(c.note[len("error: "):])
    if geo is not None and c.raw:
        geo = local_frame(c.raw)        # the plane tangent at this feature, not at the file's centre
        c = _projected([c], geo)[0]
    doors = _door_or_problem(lambda: _geojson_door(feats, c.ring, geo, unit_m))
    source_crs = json.dumps(data["crs"]) if isinstance(data.get("crs"), dict) else None
    notes = (f"longitude / latitude: projected onto the plane tangent at {geo[0]:.6f}, {geo[1]:.6f}",) if geo else ()
    return Outline(c.ring, unit=unit, unit_m=unit_m, source=f"GeoJSON candidate {index}: {c.kind}", notes=notes,
                   crs=source_crs, geo=geo, **doors)


DOOR_REACH_M = 0.5      # an opening further than this from the outline is not its door


def _geojson_door(feats, ring, geo, unit_m: float):
    """The door LineString feature's points: the one named like door (an IMDF opening too), else
    the only LineString (interior doors aside), and among several those on the outline; None: none."""
    lines = [f for f in feats if _geometry(f).get("type") == "LineString"
             and not any(INTERIOR_NAMES.search(str(n)) for n in _names(f))]
    doors = [f for f in lines if any(DOOR_NAMES.search(str(n)) for n in _names(f) + [_kind(f)])] or lines
    pts = [_door_points(_geometry(f).get("coordinates")) for f in doors]
    if geo is not None:
        pts = [tuple(to_metres(geo, point(p, "door")) for p in d) for d in pts]
    if len(pts) > 1 and len(ring) >= 3:
        from shapely.geometry import LineString, Polygon
        edge = Polygon(ring).exterior
        pts = [d for d in pts if LineString(d).distance(edge) * unit_m <= DOOR_REACH_M] or pts
    if len(pts) > 1:
        raise SeveralDoors(f"{len(pts)} LineString features could be the door: mark one with properties "
                          "kind 'door', or give --door EDGE:OFFSET")
    return pts[0] if pts else None


def _kind(feat) -> str:
    """An IMDF feature's type ('opening' is a door)."""
    return str(feat.get("feature_type", "")).replace("opening", "door")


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
