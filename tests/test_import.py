"""Outlines in (DXF, GeoJSON, SVG, IFC): the project's own exports read back as their prompts
exactly; drawings made by other libraries' own code, rotated and far from the origin, read back
to the outline they were built from within the snapping distance; what the model cannot write
is refused in one line, exit code 2, with nothing written; `design` writes plans that overlay
the source drawing."""
import json
import math
import random
import subprocess
import sys

import pytest
from shapely.geometry import Polygon, shape

from ergoshort.apps.cli import main
from ergoshort.io.export import FORMATS, export_plans
from ergoshort.io.fitting import DoorSpec, Outline, OutlineError, fit, rotate
from ergoshort.io.importer import read_outline
from ergoshort.apps.outlines import demo_prompts
from ergoshort.core.plan import METRES_PER_UNIT
from synthetic import guillotine_plan

ezdxf = pytest.importorskip("ezdxf", reason="the export extra (ezdxf) is not installed")
ifcopenshell = pytest.importorskip("ifcopenshell", reason="the export extra (ifcopenshell) is not installed")

SNAP_M = 0.05          # half a grid step on each axis, diagonally (7.03 cm / 2 * sqrt 2)
L_SHAPE = [(0, 0), (11, 0), (11, 4), (6, 4), (6, 9), (0, 9)]     # an 11 x 9 m L, metres
OFFSET = (1000.0, 2000.0)                                         # a kilometre or two from the origin


def placed(points, deg=30.0, offset=OFFSET, k=1.0):
    """Points in metres rotated by `deg` about the origin, moved by `offset`, in units of `k` m."""
    return [((x + offset[0]) / k, (y + offset[1]) / k) for x, y in rotate(points, deg, (0, 0))]


def source_polygon(k=1.0):
    return Polygon(placed(L_SHAPE, k=k))


def back_in_file(fitted):
    """The fitted outline mapped back into the file's coordinates."""
    return Polygon([fitted.frame.point(p) for p in fitted.prompt.boundary])


# --- round trips of the project's own exports ------------------------------------------------

def flat_sized(plan) -> bool:
    """At least as large as the smallest training flat (smaller outlines are refused)."""
    return plan.boundary_polygon().area * METRES_PER_UNIT ** 2 >= 63


def own_plans():
    synthetic = [guillotine_plan(random.Random(s), n_rooms=5, pid=f"g{s}") for s in range(40)]
    return [*demo_prompts(), *[p for p in synthetic if flat_sized(p)][:3]]


def test_an_outline_smaller_than_any_training_flat_is_refused(tmp_path):
    small = next(p for p in (guillotine_plan(random.Random(s), n_rooms=3, pid="small") for s in range(40))
                 if not flat_sized(p))
    f = export_plans([small], tmp_path, "geojson")[0]
    with pytest.raises(OutlineError, match="smaller than any flat the model learned from"):
        fit(read_outline(f))


def assert_round_trip(plans, tmp_path):
    for fmt in FORMATS:
        files = export_plans(plans, tmp_path / fmt, fmt)
        for plan, f in zip(plans, files):
            fitted = fit(read_outline(f))
            assert fitted.prompt.boundary == plan.canonical().boundary, (fmt, plan.id)
            assert fitted.prompt.door == plan.canonical().door, (fmt, plan.id)
            assert fitted.max_move_cm == 0 and "not moved" in fitted.report()


def test_own_exports_read_back_as_their_prompts(tmp_path):
    assert_round_trip(own_plans(), tmp_path)


@pytest.mark.rplan
def test_real_plans_exports_read_back_as_their_prompts(real_plans, tmp_path):
    assert_round_trip(real_plans[-40:], tmp_path)


def test_own_export_in_a_fitted_frame_reads_back_in_that_frame(tmp_path):
    """A plan written in a drawing's frame (rotated, far away, millimetres) fits back to the same grid."""
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    msp = doc.modelspace()
    msp.add_lwpolyline(placed(L_SHAPE, k=0.001), close=True, dxfattribs={"layer": "Boundary"})
    msp.add_line(*placed([(3, 0), (4, 0)], k=0.001), dxfattribs={"layer": "DOOR"})
    doc.saveas(tmp_path / "mm.dxf")
    fitted = fit(read_outline(tmp_path / "mm.dxf"))
    assert fitted.frame.unit == "mm"
    plan = fitted.prompt
    for fmt in FORMATS:
        f = export_plans([plan], tmp_path / fmt, fmt, frame=fitted.frame)[0]
        again = fit(read_outline(f))
        assert again.prompt.boundary == plan.boundary and again.prompt.door == plan.door, fmt
        assert back_in_file(again).hausdorff_distance(source_polygon(0.001)) < SNAP_M / 0.001, fmt


# --- drawings made by other libraries ----------------------------------------------------------

def test_dxf_made_with_ezdxf(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    msp.add_lwpolyline(placed(L_SHAPE), close=True, dxfattribs={"layer": "WALLS-OUTLINE"})
    msp.add_lwpolyline([(0, 0), (1, 0), (1, 1)], close=True, dxfattribs={"layer": "FURNITURE"})
    msp.add_line(*placed([(3, 0), (4, 0)]), dxfattribs={"layer": "DOOR"})
    doc.saveas(tmp_path / "flat.dxf")
    fitted = fit(read_outline(tmp_path / "flat.dxf"))
    assert math.isclose(fitted.angle_deg, 30.0, abs_tol=1e-6)
    assert back_in_file(fitted).hausdorff_distance(source_polygon()) < SNAP_M
    assert fitted.max_move_cm < SNAP_M * 100 and "rotated by -30.00 degrees" in fitted.report()
    assert "centred on the grid" in fitted.report()
    (dx0, dy0), (dx1, dy1) = (fitted.frame.point(p) for p in fitted.prompt.door.points)
    assert math.hypot(dx1 - dx0, dy1 - dy0) == pytest.approx(1.0, abs=0.08)


def test_dxf_door_as_a_block_insert(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.CM
    block = doc.blocks.new("FRONT_DOOR")
    block.add_line((0, 0), (90, 0))
    block.add_arc((0, 0), 90, 0, 90)
    msp = doc.modelspace()
    msp.add_lwpolyline([(x * 100, y * 100) for x, y in L_SHAPE], close=True)
    msp.add_blockref("FRONT_DOOR", (800, 0), dxfattribs={"layer": "0"})
    doc.saveas(tmp_path / "block.dxf")
    fitted = fit(read_outline(tmp_path / "block.dxf"))
    a, b = fitted.prompt.door.points
    assert a[1] == b[1] and abs(b[0] - a[0]) * METRES_PER_UNIT == pytest.approx(0.9, abs=0.08)


def test_geojson_written_with_json_and_a_door_given_by_hand(tmp_path):
    ring = placed(L_SHAPE)
    (tmp_path / "plain.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [[list(p) for p in ring + ring[:1]]]}))
    with pytest.raises(OutlineError, match="no front door"):
        fit(read_outline(tmp_path / "plain.geojson"))
    fitted = fit(read_outline(tmp_path / "plain.geojson"), door=DoorSpec.parse("0:3:1"))
    assert back_in_file(fitted).hausdorff_distance(source_polygon()) < SNAP_M
    door = [fitted.frame.point(p) for p in fitted.prompt.door.points]
    edge0 = Polygon(ring).exterior      # the door lies on the source's edge 0, 3 to 4 m along it
    assert all(edge0.distance(shape({"type": "Point", "coordinates": p})) < SNAP_M for p in door)


def test_svg_with_a_scale_and_a_transform(tmp_path):
    pts = " ".join(f"{x * 100},{-y * 100}" for x, y in L_SHAPE)     # centimetres, y down
    (tmp_path / "p.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg"><g transform="translate(500, 300) rotate(-30)">'
        f'<polygon id="outline" points="{pts}"/><line class="door" x1="300" y1="0" x2="400" y2="0"/></g></svg>')
    with pytest.raises(OutlineError, match="--scale"):
        read_outline(tmp_path / "p.svg")
    fitted = fit(read_outline(tmp_path / "p.svg", scale=0.01))
    assert math.isclose(fitted.angle_deg, 30.0, abs_tol=1e-6)
    src = Polygon([(5 + x, -3 + y) for x, y in rotate(L_SHAPE, 30, (0, 0))])     # metres, y up
    assert Polygon([tuple(v * 0.01 for v in fitted.frame.point(p)) for p in fitted.prompt.boundary]
                   ).hausdorff_distance(src) < SNAP_M


def ifc_with_spaces(path, unit_prefix="MILLI", k=0.001, door_width_m=1.0, door_name="front door", others=(),
                    upstairs_door=False, wall_m=0.0):
    """An IFC4 storey of IfcSpaces (no footprint) that tile the L, rotated and far away, in mm;
    its front door named `door_name`, more doors named `others` beside it, and with
    `upstairs_door` a storey above with a door of its own; `wall_m` apart (a wall between them)."""
    import importlib

    import numpy as np
    api = pytest.importorskip("ifcopenshell.api")
    for sub in ("root", "unit", "context", "aggregate", "profile", "geometry", "spatial"):
        importlib.import_module(f"ifcopenshell.api.{sub}")
    m = ifcopenshell.file(schema="IFC4")
    project = api.root.create_entity(m, ifc_class="IfcProject", name="test")
    api.unit.assign_unit(m, units=[api.unit.add_si_unit(m, unit_type="LENGTHUNIT", prefix=unit_prefix)])
    body = api.context.add_context(m, context_type="Model")
    body = api.context.add_context(m, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW",
                                   parent=body)
    storey = api.root.create_entity(m, ifc_class="IfcBuildingStorey", name="level 3")
    api.aggregate.assign_object(m, products=[storey], relating_object=project)
    api.geometry.edit_object_placement(m, product=storey)
    parts = [[(0, 0), (6, 0), (6, 9), (0, 9)], [(6 + wall_m, 0), (11, 0), (11, 4), (6 + wall_m, 4)]]
    for i, part in enumerate(parts):
        space = api.root.create_entity(m, ifc_class="IfcSpace", name=f"space {i}")
        api.geometry.edit_object_placement(m, product=space)
        ring = placed(part, k=k)
        profile = api.profile.add_arbitrary_profile(m, profile=ring + ring[:1])
        api.geometry.assign_representation(m, product=space, representation=api.geometry.add_profile_representation(
            m, context=body, profile=profile, depth=2.6 / k))
        api.aggregate.assign_object(m, products=[space], relating_object=storey)
    upstairs = None
    if upstairs_door:
        upstairs = api.root.create_entity(m, ifc_class="IfcBuildingStorey", name="level 4")
        api.aggregate.assign_object(m, products=[upstairs], relating_object=project)
    for x, name, where in [(3.5, door_name, storey)] + [(8.0, n, storey) for n in others] + \
            ([(9.0, "front door", upstairs)] if upstairs else []):
        door = api.root.create_entity(m, ifc_class="IfcDoor", name=name)
        door.OverallWidth = door_width_m / k
        matrix = np.eye(4)              # at its lining's corner, its width along the wall (x), as IFC places doors
        c, s_ = math.cos(math.radians(30)), math.sin(math.radians(30))
        matrix[:2, :2] = [[c, -s_], [s_, c]]
        matrix[:2, 3] = placed([(x, 0)], k=k)[0]
        api.geometry.edit_object_placement(m, product=door, matrix=matrix, is_si=False)
        api.spatial.assign_container(m, products=[door], relating_structure=where)
    m.write(str(path))


def test_ifc_made_with_ifcopenshell_from_its_spaces(tmp_path):
    ifc_with_spaces(tmp_path / "b.ifc")
    outline = read_outline(tmp_path / "b.ifc")
    assert outline.unit == "mm" and "IfcSpaces" in outline.source
    fitted = fit(outline)
    assert back_in_file(fitted).hausdorff_distance(source_polygon(0.001)) < SNAP_M / 0.001


def test_an_ifc_door_of_no_real_width_is_refused_in_one_line_unless_the_door_is_given(tmp_path):
    for width in (-5.0, 0.0):
        ifc_with_spaces(tmp_path / "w.ifc", door_width_m=width)
        outline = read_outline(tmp_path / "w.ifc")
        with pytest.raises(OutlineError, match="OverallWidth"):
            fit(outline)
        assert fit(outline, door=DoorSpec.parse("0:1:1")).prompt.door is not None


def test_an_ifc_front_door_is_the_chosen_storeys_and_named_in_several_languages(tmp_path):
    from ergoshort.io.reading import DOOR_NAMES, FRONT_NAMES, INTERIOR_NAMES
    ifc_with_spaces(tmp_path / "de.ifc", door_name="Haustür", others=("Tür Bad",), upstairs_door=True)
    outline = read_outline(tmp_path / "de.ifc", layer="level 3")
    door = shape({"type": "LineString", "coordinates": [list(p) for p in outline.door]}).centroid
    centre = placed([(3.5 + 1.0 / 2, 0)], k=0.001)[0]        # the door's middle, half its width from its corner
    assert door.distance(shape({"type": "Point", "coordinates": centre})) < 1
    for name in ("Haustuer", "Eingang", "porte d'entrée", "puerta principal", "porta d'ingresso", "voordeur"):
        assert FRONT_NAMES.search(name) and DOOR_NAMES.search(name), name
    assert not DOOR_NAMES.search("furniture")
    for name in ("Innentuer-1", "porte intérieure", "porta interna", "binnendeur"):
        assert INTERIOR_NAMES.search(name), name


def test_door_given_by_hand_wins_over_a_file_with_several_door_candidates(tmp_path):
    ring = placed(L_SHAPE)
    lines = [{"type": "Feature", "properties": {"kind": "door"},
              "geometry": {"type": "LineString", "coordinates": [list(ring[0]), [ring[0][0] + 1, ring[0][1]]]}}] * 2
    (tmp_path / "two.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"kind": "boundary"},
         "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in ring + ring[:1]]]}}, *lines]}))
    outline = read_outline(tmp_path / "two.geojson")
    with pytest.raises(OutlineError, match="2 LineString features could be the door"):
        fit(outline)
    fitted = fit(outline, door=DoorSpec.parse("0:3:1"))
    door = [fitted.frame.point(p) for p in fitted.prompt.door.points]
    assert all(Polygon(ring).exterior.distance(shape({"type": "Point", "coordinates": p})) < SNAP_M for p in door)


def test_size_outside_rplans_range_is_a_warning():
    big = [(0, 0), (17, 0), (17, 17), (0, 17)]
    fitted = fit(Outline(tuple(big), ((8, 0), (9, 0))))
    assert any("larger than RPLAN" in w for w in fitted.warnings)
    assert not fit(Outline(tuple((x, y) for x, y in L_SHAPE), ((3, 0), (4, 0)))).warnings


def test_snapping_keeps_the_ring_rectilinear_and_reports_the_largest_move():
    wobbly = [(0.01, -0.03), (11.04, 0.02), (10.98, 4.0), (6.03, 4.05), (6.0, 9.02), (-0.02, 8.97)]
    fitted = fit(Outline(tuple(wobbly), ((3, 0), (4, 0))))
    b = fitted.prompt.boundary
    assert all(p[0] == q[0] or p[1] == q[1] for p, q in zip(b, b[1:] + b[:1]))
    worst = max(back_in_file(fitted).exterior.distance(shape({"type": "Point", "coordinates": p})) for p in wobbly)
    assert fitted.max_move_cm == pytest.approx(worst * 100, abs=1e-6) and fitted.max_move_cm < 10


# --- refusals ------------------------------------------------------------------------------

def dxf(path, ring, door=((3, 0), (4, 0)), extra=()):
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    for r in (ring, *extra):
        msp.add_lwpolyline(r, close=True)
    if door:
        msp.add_line(*door, dxfattribs={"layer": "DOOR"})
    doc.saveas(path)
    return path


def geojson_with_hole(path):
    outer = [[0, 0], [10, 0], [10, 8], [0, 8], [0, 0]]
    hole = [[4, 3], [6, 3], [6, 5], [4, 5], [4, 3]]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [outer, hole]}},
        {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [[2, 0], [3, 0]]}}]}))
    return path


REFUSALS = {
    "diagonal edge": (lambda t: dxf(t / "a.dxf", [(0, 0), (10, 0), (10, 8), (3, 8), (0, 5)]), "not axis-aligned"),
    "hole": (lambda t: geojson_with_hole(t / "h.geojson"), "hole"),
    "two polygons": (lambda t: dxf(t / "two.dxf", [(0, 0), (5, 0), (5, 5), (0, 5)],
                                   extra=[[(8, 0), (12, 0), (12, 4), (8, 4)]]), "none of the 2 outlines"),
    "25 m outline": (lambda t: dxf(t / "big.dxf", [(0, 0), (25, 0), (25, 8), (0, 8)]), "25.00 x 8.00 m"),
    "door off the boundary": (lambda t: dxf(t / "d.dxf", [(0, 0), (10, 0), (10, 8), (0, 8)], door=((4, 3), (5, 3))),
                              "from the outline"),
    "narrow door": (lambda t: dxf(t / "n.dxf", [(0, 0), (10, 0), (10, 8), (0, 8)], door=((4, 0), (4.3, 0))),
                    "0.28 m wide"),
    "self-intersecting": (lambda t: dxf(t / "s.dxf", [(0, 0), (10, 0), (10, 8), (5, 8), (5, -2), (0, -2)]),
                          "not a simple polygon"),
    "three vertices": (lambda t: dxf(t / "3.dxf", [(0, 0), (10, 0), (10, 8)]), "3 vertices"),
    "curved path": (lambda t: (t / "c.svg").write_text(
        '<svg xmlns="http://www.w3.org/2000/svg" data-units="m"><path d="M0 0 L10 0 C10 5 5 8 0 8 Z"/></svg>')
        and t / "c.svg", "curve"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refusals_are_one_line_exit_2_and_write_nothing(case, tmp_path, capsys):
    make, words = REFUSALS[case]
    src = make(tmp_path)
    out = tmp_path / "out"
    code = main(["design", str(src), "--out", str(out), "--samples", "2", "--plans", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("error: ") and words in err[-1], err
    assert "Traceback" not in "\n".join(err) and not out.exists()


def test_cli_refusal_in_a_real_process(tmp_path):
    src = dxf(tmp_path / "a.dxf", [(0, 0), (10, 0), (10, 8), (3, 8), (0, 5)])
    r = subprocess.run([sys.executable, "-m", "ergoshort", "generate", "ce", "--boundary", str(src), "--out",
                        str(tmp_path / "g.jsonl"), "--decoding", "constrained"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().splitlines()[-1].startswith("error: ")
    assert "edge 3 is not axis-aligned" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "g.jsonl").exists()


# --- from a drawing to drawings ----------------------------------------------------------------

@pytest.mark.slow
def test_design_writes_every_format_over_the_source_drawing(tmp_path, capsys):
    src = dxf(tmp_path / "flat.dxf", placed(L_SHAPE), door=placed([(3, 0), (4, 0)]))
    out = tmp_path / "out"
    assert main(["design", str(src), "--model", "ce", "--out", str(out), "--samples", "2", "--plans", "2"]) == 0
    assert "rotated by -30.00 degrees" in capsys.readouterr().err
    want = source_polygon()
    for stem in ("flat-1", "flat-2"):
        doc = ezdxf.readfile(out / f"{stem}.dxf")
        polys = {e.dxf.layer: [] for e in doc.modelspace().query("LWPOLYLINE")}
        for e in doc.modelspace().query("LWPOLYLINE"):
            polys[e.dxf.layer].append(Polygon([p[:2] for p in e.get_points()]))
        boundaries = {"dxf": polys.pop("BOUNDARY")[0]}
        rooms = [p for ps in polys.values() for p in ps]
        fc = json.loads((out / f"{stem}.geojson").read_text())
        boundaries["geojson"] = next(shape(f["geometry"]) for f in fc["features"]
                                     if f["properties"]["kind"] == "boundary")
        m = ifcopenshell.open(str(out / f"{stem}.ifc"))
        storey = m.by_type("IfcBuildingStorey")[0]
        boundaries["ifc"] = Polygon([p.Coordinates for p in storey.Representation.Representations[0].Items[0].Points])
        boundaries["svg"] = Polygon(read_outline(out / f"{stem}.svg").ring)
        for fmt, b in boundaries.items():
            assert b.hausdorff_distance(want) < SNAP_M, fmt
        inside = boundaries["dxf"].buffer(1e-6)
        assert rooms and all(inside.contains(r) for r in rooms)
        assert all(a.intersection(b).area < 1e-9 for i, a in enumerate(rooms) for b in rooms[i + 1:])
    for name in ("flat.jsonl", "flat.png", "flat-fit.json"):
        assert (out / name).stat().st_size > 0
    assert main(["design", str(src), "--model", "ce", "--out", str(out), "--samples", "2", "--plans", "2"]) == 2
    assert "--force" in capsys.readouterr().err


@pytest.mark.slow
def test_generate_from_a_boundary_file(tmp_path):
    src = dxf(tmp_path / "flat.dxf", placed(L_SHAPE), door=placed([(3, 0), (4, 0)]))
    assert main(["generate", "ce", "--boundary", str(src), "--decoding", "constrained",
                 "--out", str(tmp_path / "g.jsonl")]) == 0
    from ergoshort.core.plan import read_generated
    (rec,) = read_generated(tmp_path / "g.jsonl")
    assert rec.id == "flat" and rec.plan is not None and rec.plan.boundary == fit(read_outline(src)).prompt.boundary


@pytest.mark.parametrize("suffix", [".dxf", ".geojson", ".svg", ".ifc", ".txt"])
def test_garbage_in_any_format_is_one_line(suffix, tmp_path, capsys):
    src = tmp_path / f"junk{suffix}"
    src.write_bytes(bytes(random.Random(7).randrange(256) for _ in range(3000)))
    assert main(["generate", "ce", "--boundary", str(src), "--decoding", "constrained",
                 "--out", str(tmp_path / "g.jsonl")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {src}: ") and not (tmp_path / "g.jsonl").exists()


def test_a_non_finite_coordinate_is_refused(tmp_path, capsys):
    (tmp_path / "inf.geojson").write_text('{"type": "Polygon", "coordinates": [[[1e999, 0], [1, 0], [1, 1], [0, 1]]]}')
    assert main(["design", str(tmp_path / "inf.geojson"), "--out", str(tmp_path / "o")]) == 2
    assert "not a finite number" in capsys.readouterr().err


def test_an_outline_of_thousands_of_vertices_labels_only_its_longest_edges(tmp_path):
    """A traced outline (each wall cut into 2,000 collinear pieces) fits like its rectangle, and
    its fit figure numbers at most MAX_EDGE_LABELS edges, the walls among them."""
    import matplotlib.pyplot as plt

    from ergoshort.apps.design import MAX_EDGE_LABELS, draw_fit, fit_file
    n = 2000
    ring = ([(i * 10 / n, 0) for i in range(n)] + [(10, i * 8 / n) for i in range(n)]
            + [(10 - i * 10 / n, 8) for i in range(n)] + [(0, 8 - i * 8 / n) for i in range(n)])
    ring[n // 2] = (5, -0.5)        # a 0.5 m notch: two edges far longer than the facets
    src = tmp_path / "traced.geojson"
    src.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"kind": "boundary"}, "geometry": {"type": "Polygon", "coordinates": [ring]}},
        {"type": "Feature", "properties": {"kind": "door"}, "geometry": {"type": "LineString",
                                                                          "coordinates": [[3, 8], [4, 8]]}}]}))
    fitted = fit_file(src, tolerance_m=0.6)
    fig, ax = plt.subplots()
    draw_fit(fitted, ax)
    labels = [int(t.get_text()) for t in ax.texts]
    plt.close(fig)
    assert 0 < len(labels) <= MAX_EDGE_LABELS < len(ring) / 20
    assert {n // 2 - 1, n // 2} <= set(labels)          # the two long edges of the detour are numbered


def test_a_door_block_of_nested_inserts_is_refused_quickly(tmp_path, capsys):
    """8 levels of blocks each inserting the next 10 times (10**8 lines expanded): refused by the
    count of what it draws, in one line, before any expansion runs away."""
    import time
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    leaf = doc.blocks.new("L0")
    leaf.add_line((0, 0), (1, 0))
    for level in range(1, 9):
        block = doc.blocks.new(f"L{level}")
        for k in range(10):
            block.add_blockref(f"L{level - 1}", (k * 0.01, 0))
    msp = doc.modelspace()
    msp.add_lwpolyline([(0, 0), (10, 0), (10, 8), (0, 8)], close=True)
    msp.add_blockref("L8", (3, 0), dxfattribs={"layer": "DOOR"})
    doc.saveas(tmp_path / "nested.dxf")
    t = time.perf_counter()
    assert main(["design", str(tmp_path / "nested.dxf"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "door block 'L8'" in err[0] and "entities" in err[0]
    assert time.perf_counter() - t < 30 and not (tmp_path / "o").exists()


@pytest.mark.parametrize("points,words", [("nan,nan 1,0 1,1 0,1", "'nan'"), ("hello", "'hello'"),
                                           ("0,0 10m,0 10,8 0,8", "'10m'")])
def test_an_svg_points_list_holds_numbers_only(points, words, tmp_path, capsys):
    src = tmp_path / "s.svg"
    src.write_text(f"<svg xmlns='http://www.w3.org/2000/svg' data-units='m'><polygon id='boundary' points='{points}'/>"
                   "<line id='door' x1='3' y1='0' x2='4' y2='0'/></svg>")
    assert main(["design", str(src), "--out", str(tmp_path / "o")]) == 2
    assert f"a points list has {words}, not a number" in capsys.readouterr().err


def test_an_svg_rect_of_negative_width_is_refused(tmp_path, capsys):
    src = tmp_path / "r.svg"
    src.write_text("<svg xmlns='http://www.w3.org/2000/svg' data-units='m'><rect id='boundary' x='0' y='0' "
                   "width='-10' height='8'/><line id='door' x1='-3' y1='0' x2='-4' y2='0'/></svg>")
    assert main(["design", str(src), "--out", str(tmp_path / "o")]) == 2
    assert "both must be positive" in capsys.readouterr().err


def test_design_refuses_a_drawing_before_torch_loads(tmp_path):
    """A refusal is said at once: neither the model nor torch is imported to say it."""
    import subprocess
    import sys
    (tmp_path / "no_door.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg">'
                                          '<polygon id="boundary" points="0,0 4,0 4,3 0,3"/></svg>')
    code = ("import sys; from ergoshort.apps.cli import main; "
            f"rc = main(['design', {str(tmp_path / 'no_door.svg')!r}, '--out', {str(tmp_path / 'out')!r}, "
            "'--scale', '1']); print(rc, 'torch' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["2", "False"], done.stdout + done.stderr
    assert "a room or a piece of furniture" in done.stderr, done.stderr


def test_the_plans_go_back_in_the_geojsons_own_crs(tmp_path):
    """A GeoJSON in a projected CRS (ETRS89 / UTM 32N, a kilometre from its origin) is written back
    naming the same CRS, its plan in place."""
    ring = [(x + 691000.0, y + 5334000.0) for x, y in placed(L_SHAPE)]
    crs = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::25832"}}
    (tmp_path / "utm.geojson").write_text(json.dumps({"type": "FeatureCollection", "crs": crs, "features": [
        {"type": "Feature", "properties": {"name": "boundary"},
         "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in ring + ring[:1]]]}}]}))
    fitted = fit(read_outline(tmp_path / "utm.geojson"), door=DoorSpec.parse("0:3:1"))
    out = json.loads(export_plans([fitted.prompt], tmp_path / "out", "geojson", frame=fitted.frame)[0].read_text())
    assert out["crs"] == crs
    boundary = next(shape(f["geometry"]) for f in out["features"] if f["id"] == "boundary")
    assert boundary.hausdorff_distance(Polygon(ring)) < SNAP_M
    plain = json.loads(export_plans([fitted.prompt], tmp_path / "own", "geojson")[0].read_text())
    assert plain["crs"] != crs          # the project's own frame says it is a local one


def test_two_outlines_of_one_file_get_plans_of_their_own_names(tmp_path):
    from ergoshort.apps.design import fit_file
    ring = placed(L_SHAPE)
    feature = lambda fid, dx: {"type": "Feature", "id": fid, "geometry": {"type": "Polygon", "coordinates": [  # noqa: E731
        [[x + dx, y] for x, y in ring + ring[:1]]]}}
    (tmp_path / "block.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        feature("flat A", 0), feature("../flat B", 40)]}))
    names = [fit_file(tmp_path / "block.geojson", layer, "0:3:1").prompt.id for layer in ("flat A", "../flat B")]
    assert names == ["block-flat_A", "block-.._flat_B"]          # file names: no path separator survives


def test_a_longitude_latitude_outline_is_fitted_in_metres_and_written_back_in_degrees(tmp_path):
    """GeoJSON's default coordinates (WGS 84 degrees, no crs member) are projected onto the plane
    tangent at the outline; the plan goes back to degrees and lands on the source within 2 cm."""
    from ergoshort.io.export import to_geojson
    from ergoshort.io.geodesy import local_frame, metres_per_degree, to_metres
    mx, my = metres_per_degree(48.1)
    local = placed(L_SHAPE, offset=(0.0, 0.0))
    (ax, ay), (bx, by) = local[0], local[1]
    deg = lambda x, y: [11.5 + x / mx, 48.1 + y / my]  # noqa: E731
    ring = [tuple(deg(x, y)) for x, y in local]
    door = [deg(ax + (bx - ax) * t, ay + (by - ay) * t) for t in (0.2, 0.3)]
    (tmp_path / "deg.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in ring + ring[:1]]]}},
        {"type": "Feature", "properties": {"kind": "door"}, "geometry": {"type": "LineString", "coordinates": door}}]}))
    outline = read_outline(tmp_path / "deg.geojson")
    assert outline.geo is not None and outline.unit == "m"
    fitted = fit(outline)
    out = to_geojson(fitted.prompt, fitted.frame)
    back = next(f for f in out["features"] if f["id"] == "boundary")["geometry"]["coordinates"][0]
    assert all(-180 <= x <= 180 and -90 <= y <= 90 for x, y in back) and "units" not in out
    frame = local_frame(ring)
    metres = lambda pts: Polygon([to_metres(frame, p) for p in pts])  # noqa: E731
    assert metres(back).hausdorff_distance(metres(ring)) < SNAP_M + 0.02


def test_design_proposes_the_front_door_where_the_drawing_has_none(tmp_path, capsys):
    """No door drawn and none given: design tries a door in the middle of each of the longest
    edges, keeps the one whose constrained plan ranks best, and says where it put it."""
    src = dxf(tmp_path / "nd.dxf", [(0, 0), (11, 0), (11, 9), (0, 9)], door=None)
    code = main(["design", str(src), "--out", str(tmp_path / "out"), "--samples", "2", "--plans", "1"])
    err = capsys.readouterr().err
    assert code == 0, err
    line = next(x for x in err.splitlines() if "the front door is proposed on edge" in x)
    edge = int(line.split("proposed on edge ")[1].split(",")[0])
    assert edge in (0, 1, 2, 3) and "--door EDGE:OFFSET overrides" in line
    record = json.loads((tmp_path / "out" / "nd-fit.json").read_text())
    a, b, c, d, e, f = record["frame"]["matrix"]
    (x0, y0), (x1, y1) = record["prompt"]["door"]
    mid = (a * (x0 + x1) / 2 + b * (y0 + y1) / 2 + c, d * (x0 + x1) / 2 + e * (y0 + y1) / 2 + f)
    ring = [(0, 0), (11, 0), (11, 9), (0, 9)]
    want = ((ring[edge][0] + ring[(edge + 1) % 4][0]) / 2, (ring[edge][1] + ring[(edge + 1) % 4][1]) / 2)
    assert math.dist(mid, want) < 0.1, (mid, want)      # the door is where the note says
