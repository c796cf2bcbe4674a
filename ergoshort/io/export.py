"""Plans out to the tools architects use: SVG, GeoJSON, DXF and IFC, all in metres.

Coordinates. A plan lives on RPLAN's 256 grid with y growing downwards (image rows). Every
export converts a grid point (x, y) to metres as

    X = x * scale,   Y = (256 - y) * scale        (scale = 18/256 m per unit by default)

so the plan sits in the positive quadrant with y pointing up (north), as CAD and GIS expect, and
looks the same as in the project's figures. SVG keeps its own y-down axis and simply draws the
plan as the figures do (1 SVG user unit = 1 m). Room polygons come out counter-clockwise (y up).

DXF needs `ezdxf` and IFC needs `ifcopenshell` (the `export` extra); SVG and GeoJSON need nothing.
See docs/export.md for what each file holds.
"""
from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Callable, Iterable

from ..knowledge.doors import interior_doors
from ..core.errors import UserError
from ..core.plan import GRID, METRES_PER_UNIT, FloorPlan, RoomType, atomic_write, read_generated
from ..core.safefile import refuse_link_folder, write_via

FORMATS = ("svg", "geojson", "dxf", "ifc")
SUFFIX = {"svg": ".svg", "geojson": ".geojson", "dxf": ".dxf", "ifc": ".ifc"}
STOREY_HEIGHT_M = 2.8      # IfcSpace extrusion (a typical residential floor-to-ceiling height)
DOOR_HEIGHT_M = 2.1        # IfcDoor overall height
DOOR_COLOUR = "#D62728"    # as in the figures
# GeoJSON (RFC 7946) only knows WGS 84 longitude/latitude; these files are in a local engineering
# frame instead and say so with the 2008 spec's named-CRS member, so no tool mistakes them for degrees.
LOCAL_CRS = {"type": "name", "properties": {"name": "ergoshort:local-metres (x east, y north, origin at "
                                                   "the grid's lower-left corner)"}}


class ExportError(UserError, RuntimeError):
    """An export that cannot be done (a missing library, an existing file); the message says which."""


MIN_SCALE_M, MAX_SCALE_M = 1e-4, 10.0     # a plan from 2.6 cm to 2.6 km across: any real drawing


def parse_scale(text: str | float) -> float:
    """Metres per grid unit from '18/256', '0.0703125' or a number.

    >>> parse_scale("18/256")
    0.0703125
    >>> parse_scale("0")
    Traceback (most recent call last):
    ...
    ValueError: --scale-m must be a positive number or fraction like 18/256, got '0'
    """
    try:
        value = float(Fraction(str(text).strip()))
    except (ValueError, ZeroDivisionError):
        value = 0.0
    if not value > 0:
        raise ValueError(f"--scale-m must be a positive number or fraction like 18/256, got {text!r}")
    if not MIN_SCALE_M <= value <= MAX_SCALE_M:
        raise ValueError(f"--scale-m must be from {MIN_SCALE_M:g} to {MAX_SCALE_M:g} metres per grid unit "
                         f"(RPLAN: 18/256), got {text!r}")
    return value


UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}   # metres per file unit


@dataclass(frozen=True)
class Frame:
    """Grid -> file coordinates, y up.

    The project's own frame (no `matrix`) puts the grid in the positive quadrant in metres. A fitted
    outline (`ergoshort.io.fitting`) carries the affine map back to its source drawing, so a plan
    written with that frame overlays the drawing it came from: `matrix` is (a, b, c, d, e, f) with
    X = a x + b y + c and Y = d x + e y + f, in `unit`s.
    """
    scale: float = METRES_PER_UNIT
    matrix: tuple | None = None
    unit: str = "m"
    unit_m: float = 1.0         # metres per file unit (an SVG's user unit may be any length)
    crs: str | None = None      # the source drawing's coordinate reference system (GeoJSON's member, as JSON)
    geo: tuple | None = None    # file units are metres on the plane tangent at (lon0, lat0, m/deg E, m/deg N)

    @property
    def affine(self) -> tuple:
        """(a, b, c, d, e, f); the project's own frame is X = x s, Y = (256 - y) s."""
        return self.matrix or (self.scale, 0.0, 0.0, 0.0, -self.scale, GRID * self.scale)

    def point(self, p) -> tuple[float, float]:
        a, b, c, d, e, f = self.affine
        return (a * p[0] + b * p[1] + c, d * p[0] + e * p[1] + f)

    def ring(self, pts) -> list[tuple[float, float]]:
        """Counter-clockwise in the y-up frame (the flip turns the canonical ring around)."""
        ring = [self.point(p) for p in pts]
        if _signed_area(ring) < 0:
            ring.reverse()
        return ring

    def length(self, metres: float) -> float:
        """A length in metres (a text height, a stroke) in file units."""
        return metres / self.unit_m


DXF_UNITS = {"m": 6, "cm": 5, "mm": 4, "in": 1, "ft": 2}        # $INSUNITS codes (AutoCAD DXF reference)
IFC_PREFIX = {"m": None, "cm": "CENTI", "mm": "MILLI"}


def metric(frame: Frame) -> Frame:
    """The same placement in metres."""
    return Frame(frame.scale, tuple(v * frame.unit_m for v in frame.affine), "m", 1.0, frame.crs, frame.geo)


def geographic(frame: Frame) -> Frame:
    """A frame on a source in longitude and latitude (`Frame.geo`) as longitude and latitude:
    the tangent plane's metres back to degrees, one more affine map (`io.geodesy`)."""
    if frame.geo is None:
        return frame
    lon0, lat0, mx, my = frame.geo
    a, b, c, d, e, f = metric(frame).affine
    return Frame(frame.scale, (a / mx, b / mx, lon0 + c / mx, d / my, e / my, lat0 + f / my), "deg", 1.0,
                 frame.crs)


def _signed_area(ring) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ring, ring[1:] + ring[:1]))


def room_area_m2(plan: FloorPlan, i: int, scale: float = METRES_PER_UNIT) -> float:
    """The room's shapely area in square metres (the value every format records)."""
    return plan.room_polygons()[i].area * scale * scale


def type_name(t: RoomType) -> str:
    """The short name used in programmes and exports: 'kitchen', 'second', 'wall_in'."""
    return RoomType(t).name.lower()


def _fmt(v: float) -> str:
    return f"{v:.10f}".rstrip("0").rstrip(".")


# --- SVG -------------------------------------------------------------------------------------

def to_svg(plan: FloorPlan, frame: Frame = Frame()) -> str:
    """A standalone SVG at 1:100 (1 m = 10 mm on paper). User units are the frame's file units
    (metres in the project's own frame) with y down, as SVG has it: an SVG point is (X, -Y)."""
    from xml.sax.saxutils import escape, quoteattr
    scale, k = frame.scale, frame.length(1.0)            # metres per grid unit, file units per metre
    at = lambda p: (lambda q: (q[0], -q[1]))(frame.point(p))  # noqa: E731
    corners = [at(p) for p in plan.boundary]
    pad = 1.0 * k
    x0, y0 = min(x for x, _ in corners) - pad, min(y for _, y in corners) - pad
    w = max(x for x, _ in corners) - x0 + pad
    h = max(y for _, y in corners) - y0 + pad + 1.0 * k
    pts = lambda ring: " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in map(at, ring))  # noqa: E731
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{_fmt(w / k * 10)}mm" height="{_fmt(h / k * 10)}mm" '
           f'viewBox="{_fmt(x0)} {_fmt(y0)} {_fmt(w)} {_fmt(h)}" data-units="{frame.unit}" '
           f'data-scale-m="{_fmt(scale)}">',
           f"<title>{escape(xml_text(plan.id) or 'plan')}</title>",
           f'<g id="rooms" stroke="#444444" stroke-width="{_fmt(0.04 * k)}" font-family="sans-serif" '
           f'font-size="{_fmt(0.32 * k)}" text-anchor="middle">']
    polys = plan.room_polygons()
    for i, (room, poly) in enumerate(zip(plan.rooms, polys)):
        area = poly.area * scale * scale
        t = RoomType(room.type)
        out.append(f'<polygon class="room" data-index="{i}" data-type={quoteattr(type_name(t))} '
                   f'data-rplan-type="{int(t)}" data-area-m2="{area!r}" fill="{t.color}" '
                   f'points="{pts(room.polygon)}"/>')
        c = poly.representative_point() if not poly.is_empty else None
        if c is not None and not c.is_empty:
            cx, cy = at((c.x, c.y))
            out.append(f'<text x="{_fmt(cx)}" y="{_fmt(cy)}" stroke="none" fill="#222222">{escape(t.label)}'
                       f'<tspan x="{_fmt(cx)}" dy="{_fmt(0.38 * k)}">{area:.1f} m²</tspan></text>')
    out.append("</g>")
    out.append(f'<polygon id="boundary" fill="none" stroke="#000000" stroke-width="{_fmt(0.12 * k)}" '
               f'points="{pts(plan.boundary)}"/>')
    (ax, ay), (bx, by) = map(at, plan.door.points)
    out.append(f'<line id="door" x1="{_fmt(ax)}" y1="{_fmt(ay)}" x2="{_fmt(bx)}" '
               f'y2="{_fmt(by)}" stroke="{DOOR_COLOUR}" stroke-width="{_fmt(0.25 * k)}"/>')
    out.append(f'<g id="interior-doors" stroke="#FFFFFF" stroke-width="{_fmt(0.1 * k)}">')
    for d in interior_doors(plan):
        (ax, ay), (bx, by) = at(d.a), at(d.b)
        out.append(f'<line class="interior-door" data-rooms="{d.rooms[0]} {d.rooms[1]}" x1="{_fmt(ax)}" '
                   f'y1="{_fmt(ay)}" x2="{_fmt(bx)}" y2="{_fmt(by)}"/>')
    out.append("</g>")
    # Scale bar: 1 m ticks, as long as fits (at most 5 m), under the plan.
    n = max(1, min(5, int((w - 2 * pad) / k)))
    sx, sy = x0 + pad, y0 + h - 0.6 * k
    out.append(f'<g id="scale-bar" font-family="sans-serif" font-size="{_fmt(0.3 * k)}">')
    for i in range(n):
        out.append(f'<rect x="{_fmt(sx + i * k)}" y="{_fmt(sy)}" width="{_fmt(k)}" height="{_fmt(0.15 * k)}" '
                   f'fill="{"#000000" if i % 2 == 0 else "#FFFFFF"}" stroke="#000000" stroke-width="{_fmt(0.02 * k)}"/>')
    out.append(f'<text x="{_fmt(sx + (n + 0.2) * k)}" y="{_fmt(sy + 0.15 * k)}">{n} m</text></g>')
    out.append("</svg>\n")
    return "\n".join(out)


# --- GeoJSON ---------------------------------------------------------------------------------

def to_geojson(plan: FloorPlan, frame: Frame = Frame()) -> dict:
    """A FeatureCollection: one Polygon per room, the boundary (Polygon), the door (LineString)
    and each interior door's opening (LineString, kind 'interior door', `doors.interior_doors`)."""
    f, scale = geographic(frame), frame.scale
    closed = lambda ring: [list(p) for p in ring] + [list(ring[0])]  # noqa: E731
    feats = []
    for i, (room, poly) in enumerate(zip(plan.rooms, plan.room_polygons())):
        t = RoomType(room.type)
        feats.append({"type": "Feature", "id": f"room-{i}",
                      "geometry": {"type": "Polygon", "coordinates": [closed(f.ring(room.polygon))]},
                      "properties": {"kind": "room", "index": i, "type": type_name(t), "label": t.label,
                                     "rplan_type": int(t), "area_m2": poly.area * scale * scale}})
    feats.append({"type": "Feature", "id": "boundary",
                  "geometry": {"type": "Polygon", "coordinates": [closed(f.ring(plan.boundary))]},
                  "properties": {"kind": "boundary", "area_m2": plan.boundary_polygon().area * scale * scale}})
    feats.append({"type": "Feature", "id": "door",
                  "geometry": {"type": "LineString", "coordinates": [list(f.point(p)) for p in plan.door.points]},
                  "properties": {"kind": "door", "width_m": plan.door_segment().length * scale}})
    for k, d in enumerate(interior_doors(plan)):
        feats.append({"type": "Feature", "id": f"interior-door-{k}",
                      "geometry": {"type": "LineString", "coordinates": [list(f.point(p)) for p in (d.a, d.b)]},
                      "properties": {"kind": "interior door", "rooms": list(d.rooms), "width_m": d.width_m}})
    if frame.geo is not None:       # RFC 7946: longitude and latitude on WGS 84 need no crs member
        return {"type": "FeatureCollection", "name": plan.id, **({"crs": json.loads(frame.crs)} if frame.crs else {}),
                "features": feats}
    crs = LOCAL_CRS if frame.matrix is None else json.loads(frame.crs) if frame.crs else \
        {"type": "name", "properties": {"name": "the source drawing's frame"}}
    return {"type": "FeatureCollection", "name": plan.id, "crs": crs, "units": frame.unit, "features": feats}


# --- DXF -------------------------------------------------------------------------------------

def _need(module: str, fmt: str):
    import importlib
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ExportError(f"{fmt} export needs {module.split('.')[0]}: pip install -e '.[export]'") from None


def layer_name(t: RoomType) -> str:
    return f"ROOM-{RoomType(t).name}"


def to_dxf(plan: FloorPlan, path: str | Path, frame: Frame = Frame()) -> None:
    """DXF R2010 in the frame's units (metres in the project's own frame): a layer per room type
    (in its colour) with closed LWPOLYLINEs and TEXT labels, the boundary on BOUNDARY, the door
    on DOOR and the interior doors' openings (`doors.interior_doors`) on INTERIOR_DOORS."""
    ezdxf = _need("ezdxf", "DXF")
    from ezdxf.enums import TextEntityAlignment
    f, scale = frame, frame.scale
    doc = ezdxf.new("R2010")
    doc.units = DXF_UNITS.get(frame.unit, 0)       # 0: unitless (an SVG's user units)
    doc.header["$MEASUREMENT"] = 0 if frame.unit in ("in", "ft") else 1   # imperial or metric
    msp = doc.modelspace()

    def layer(name, hex_colour):
        if name not in doc.layers:
            lay = doc.layers.add(name)
            lay.rgb = tuple(int(hex_colour[k:k + 2], 16) for k in (1, 3, 5))
        return name

    for i, (room, poly) in enumerate(zip(plan.rooms, plan.room_polygons())):
        t = RoomType(room.type)
        name = layer(layer_name(t), t.color)
        msp.add_lwpolyline(f.ring(room.polygon), close=True, dxfattribs={"layer": name})
        c = poly.representative_point()
        if not c.is_empty:
            msp.add_text(f"{t.label} {poly.area * scale * scale:.1f} m2", height=f.length(0.25),
                         dxfattribs={"layer": name}).set_placement(f.point((c.x, c.y)),
                                                                  align=TextEntityAlignment.MIDDLE_CENTER)
    msp.add_lwpolyline(f.ring(plan.boundary), close=True, dxfattribs={"layer": layer("BOUNDARY", "#000000")})
    msp.add_line(*[f.point(p) for p in plan.door.points], dxfattribs={"layer": layer("DOOR", DOOR_COLOUR)})
    for d in interior_doors(plan):
        msp.add_line(f.point(d.a), f.point(d.b), dxfattribs={"layer": layer("INTERIOR_DOORS", "#444444")})
    doc.saveas(path)


# --- IFC -------------------------------------------------------------------------------------

def to_ifc(plan: FloorPlan, path: str | Path, frame: Frame = Frame(),
           storey_height: float = STOREY_HEIGHT_M) -> None:
    """IFC4 in metres (or the frame's millimetres or centimetres): project / site / building /
    storey; an IfcSpace per room (Name 'room i', LongName its type) extruded to `storey_height`,
    with its net floor area in m2; an IfcDoor at the front door and one ('interior door: ...') at
    each interior door (`doors.interior_doors`); the boundary as the storey's FootPrint curve."""
    ifcopenshell = _need("ifcopenshell", "IFC")
    for sub in ("root", "unit", "context", "aggregate", "profile", "geometry", "spatial", "pset"):
        _need(f"ifcopenshell.api.{sub}", "IFC")
    api = ifcopenshell.api
    if frame.unit not in IFC_PREFIX:      # IFC's SI units: a foot or inch frame is written in metres
        frame = metric(frame)
    f = frame
    m = ifcopenshell.file(schema="IFC4")
    storey, body = _ifc_storey(m, api, plan, f)
    _ifc_spaces(m, api, plan, f, body, storey, storey_height)
    _ifc_door(m, api, plan, f, storey)
    m.write(str(path))


def _ifc_storey(m, api, plan: FloorPlan, f: Frame):
    """Project (with its units), site, building and storey, the boundary as the storey's
    FootPrint; (the storey, the body context for the spaces)."""
    project = api.root.create_entity(m, ifc_class="IfcProject", name=plan.id or "ergoshort plan")
    api.unit.assign_unit(m, units=[api.unit.add_si_unit(m, unit_type="LENGTHUNIT", prefix=IFC_PREFIX[f.unit]),
                                   *(api.unit.add_si_unit(m, unit_type=u) for u in ("AREAUNIT", "VOLUMEUNIT"))])
    model = api.context.add_context(m, context_type="Model")
    body = api.context.add_context(m, context_type="Model", context_identifier="Body",
                                   target_view="MODEL_VIEW", parent=model)
    plan_ctx = api.context.add_context(m, context_type="Plan")
    footprint = api.context.add_context(m, context_type="Plan", context_identifier="FootPrint",
                                        target_view="PLAN_VIEW", parent=plan_ctx)
    site = api.root.create_entity(m, ifc_class="IfcSite", name="site")
    building = api.root.create_entity(m, ifc_class="IfcBuilding", name="apartment")
    storey = api.root.create_entity(m, ifc_class="IfcBuildingStorey", name="apartment floor")
    api.aggregate.assign_object(m, products=[site], relating_object=project)
    api.aggregate.assign_object(m, products=[building], relating_object=site)
    api.aggregate.assign_object(m, products=[storey], relating_object=building)
    for product in (site, building, storey):
        api.geometry.edit_object_placement(m, product=product)
    ring = f.ring(plan.boundary)
    curve = m.createIfcPolyline([m.createIfcCartesianPoint(p) for p in ring + ring[:1]])
    api.geometry.assign_representation(m, product=storey, representation=m.createIfcShapeRepresentation(
        footprint, "FootPrint", "Curve2D", [curve]))
    return storey, body


def _ifc_spaces(m, api, plan: FloorPlan, f: Frame, body, storey, storey_height: float) -> None:
    """An IfcSpace per room, extruded to the storey height, with its floor areas."""
    spaces = []
    for i, (room, poly) in enumerate(zip(plan.rooms, plan.room_polygons())):
        t = RoomType(room.type)
        space = api.root.create_entity(m, ifc_class="IfcSpace", name=f"room {i}")
        space.LongName = t.label
        space.ObjectType = type_name(t)
        api.geometry.edit_object_placement(m, product=space)
        r = f.ring(room.polygon)
        profile = api.profile.add_arbitrary_profile(m, profile=r + r[:1], name=f"room {i}")
        api.geometry.assign_representation(m, product=space, representation=api.geometry.add_profile_representation(
            m, context=body, profile=profile, depth=f.length(storey_height)))
        qto = api.pset.add_qto(m, product=space, name="Qto_SpaceBaseQuantities")
        area = poly.area * f.scale * f.scale
        api.pset.edit_qto(m, qto=qto, properties={"NetFloorArea": area, "GrossFloorArea": area,
                                                  "Height": f.length(storey_height)})
        spaces.append(space)
    if spaces:
        api.aggregate.assign_object(m, products=spaces, relating_object=storey)


def _ifc_door(m, api, plan: FloorPlan, f: Frame, storey) -> None:
    """The front door and the interior doors: each an IfcDoor of its width, placed at its first
    end with its x axis along it (IFC's door placement), in the storey."""
    import numpy as np
    openings = [("front door", plan.door.points)]
    for d in interior_doors(plan):
        names = [type_name(RoomType(plan.rooms[i].type)) for i in d.rooms]
        openings.append((f"interior door: {names[1]} from {names[0]}", (d.a, d.b)))
    doors = []
    for name, points in openings:
        door = api.root.create_entity(m, ifc_class="IfcDoor", name=name)
        (ax, ay), (bx, by) = [f.point(p) for p in points]
        door.OverallWidth = f.length(float(np.hypot(points[1][0] - points[0][0], points[1][1] - points[0][1])) * f.scale)
        door.OverallHeight = f.length(DOOR_HEIGHT_M)
        length = float(np.hypot(bx - ax, by - ay)) or 1.0
        matrix = np.eye(4)          # as IFC places a door: at a corner of its lining, its width along x
        matrix[:2, 0] = [(bx - ax) / length, (by - ay) / length]
        matrix[:2, 1] = [-(by - ay) / length, (bx - ax) / length]
        matrix[:3, 3] = [ax, ay, 0.0]
        api.geometry.edit_object_placement(m, product=door, matrix=matrix, is_si=False)   # file units
        doors.append(door)
    api.spatial.assign_container(m, products=doors, relating_structure=storey)


# --- files -----------------------------------------------------------------------------------

def safe_name(plan_id: str, fallback: str) -> str:
    """A file stem from a plan id: letters, digits, '.', '_' and '-' kept, the rest '_'.

    >>> safe_name("rplan/123 a", "plan-1")
    'rplan_123_a'
    >>> safe_name("../..", "plan-7")
    'plan-7'
    """
    stem = re.sub(r"[^A-Za-z0-9._-]", "_", plan_id).strip("._")
    return stem or fallback


def xml_text(text: str) -> str:
    """`text` without the characters XML 1.0 cannot hold (NUL, ESC and the other C0 controls but
    tab and newlines, lone surrogates), so that an id from any source makes well-formed XML.

    >>> xml_text("a" + chr(0) + "b" + chr(27) + "c" + chr(9) + "d")
    'abc\\td'
    """
    return "".join(c for c in text if c in "\t\n\r" or (" " <= c <= "\ud7ff") or ("\ue000" <= c <= "\ufffd")
                   or c >= "\U00010000")


WRITERS: dict[str, Callable] = {
    "svg": lambda plan, path, frame: atomic_write(path, [to_svg(plan, frame)]),
    "geojson": lambda plan, path, frame: atomic_write(
        path, [json.dumps(to_geojson(plan, frame), indent=1, allow_nan=False) + "\n"]),
    "dxf": to_dxf,
    "ifc": to_ifc,
}


def file_stems(plans: list[FloorPlan]) -> list[str]:
    """A file stem per plan from its id, made safe (`safe_name`) and unique (`-2`, `-3`, ...)."""
    used: set[str] = set()
    stems = []
    for n, plan in enumerate(plans, 1):
        stem = base = safe_name(plan.id, f"plan-{n}")
        k = 2
        while stem in used:
            stem, k = f"{base}-{k}", k + 1
        used.add(stem)
        stems.append(stem)
    return stems


def targets(plans: list[FloorPlan], out: str | Path, fmt: str) -> list[Path]:
    """One file per plan in `out`, named by plan id (made safe and unique)."""
    if fmt not in WRITERS:
        raise ExportError(f"unknown format {fmt!r}: use one of {', '.join(FORMATS)}")
    return [Path(out) / (stem + SUFFIX[fmt]) for stem in file_stems(plans)]


def refuse_existing(paths: list[Path], force: bool) -> None:
    """Before anything is written: no folder it goes in is a link (files would land where the
    link points), every name fits the file system, and none exists unless `force`."""
    for folder in sorted({t.parent for t in paths}):
        refuse_link_folder(folder)
    for t in paths:
        if len(os.fsencode(t.name)) > MAX_NAME_BYTES:
            raise ExportError(f"{t.name[:40]}...: a name of {len(os.fsencode(t.name))} bytes; file systems allow "
                              f"{MAX_NAME_BYTES} (shorten the plan id or the drawing's name)")
    clash = [t for t in paths if t.exists()]
    if clash and not force:
        raise ExportError(f"{clash[0]} exists ({len(clash)} of {len(paths)} files would be replaced; "
                          f"--force replaces them)")


MAX_NAME_BYTES = 255      # NAME_MAX on Linux, macOS and Windows file systems


def export_plans(plans: Iterable[FloorPlan], out: str | Path, fmt: str, scale: float = METRES_PER_UNIT,
                 force: bool = False, frame: Frame | None = None) -> list[Path]:
    """Write one file per plan into `out`, in `frame` (default: the project's own frame at `scale`).
    Existing files are refused (ExportError, nothing written) unless `force`."""
    plans = list(plans)
    frame = frame or Frame(scale)
    paths = targets(plans, out, fmt)
    if fmt in ("dxf", "ifc"):
        _need("ezdxf" if fmt == "dxf" else "ifcopenshell", fmt.upper())
    refuse_existing(paths, force)
    Path(out).mkdir(parents=True, exist_ok=True)
    for plan, target in zip(plans, paths):
        if fmt in ("dxf", "ifc"):   # the libraries write the file themselves: in a private folder, then renamed
            write_via(target, lambda tmp, plan=plan: WRITERS[fmt](plan, tmp, frame))
        else:
            WRITERS[fmt](plan, target, frame)
    return paths


def read_plans_for_export(path: str | Path) -> tuple[list[FloorPlan], list[str]]:
    """The parsable plans of a JSON Lines file, and the ids (or line numbers) of those skipped."""
    plans, skipped = [], []
    for g in read_generated(path):
        if g.plan is not None:
            plans.append(g.plan)
        else:
            skipped.append(g.id.replace("line-", "line ") if g.code == "malformed" else g.id)
    return plans, skipped
