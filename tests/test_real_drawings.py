"""What real drawings hold, made small: walls as lines, rooms apart by their walls, several
outlines in one file, floor-plan SVG conventions, longitude / latitude, indoor maps, and no
door drawn. Each is read as `design` reads it (docs/import.md, "Real drawings")."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from shapely.geometry import Polygon

from ergoshort.apps.cli import main
from ergoshort.io import shapes
from ergoshort.io.candidates import Candidate, choose
from ergoshort.io.fitting import OutlineError, fit
from ergoshort.io.importer import list_candidates, read_outline

from test_import import L_SHAPE, SNAP_M, back_in_file, ifc_with_spaces, source_polygon

ezdxf = pytest.importorskip("ezdxf")

FLAT = [(0, 0), (11, 0), (11, 9), (0, 9)]


def walls_as_lines(path, outer=FLAT, thickness=0.25, door=(4.0, 5.0), extra_layer=None):
    """A flat's walls drawn as LINEs, the way most DXF plans are: an outer and an inner face,
    the front door a gap in the bottom wall with jambs; a couch on its own layer."""
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    (x0, y0), (x1, _), (_, y1) = outer[0], outer[1], outer[2]
    t = thickness
    for face in ([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], [(x0 + t, y0 + t), (x1 - t, y0 + t), (x1 - t, y1 - t), (x0 + t, y1 - t)]):
        for a, b in zip(face, face[1:] + face[:1]):
            if a[1] == b[1] == face[0][1]:       # the bottom wall: leave the door's gap
                msp.add_line(a, (door[0], a[1]), dxfattribs={"layer": "WALLS"})
                msp.add_line((door[1], a[1]), b, dxfattribs={"layer": "WALLS"})
            else:
                msp.add_line(a, b, dxfattribs={"layer": "WALLS"})
    for x in door:
        msp.add_line((x, y0), (x, y0 + t), dxfattribs={"layer": "WALLS"})
    msp.add_arc((door[0], y0 + t), door[1] - door[0], 0, 90, dxfattribs={"layer": "DOORS"})
    msp.add_lwpolyline([(2, 6), (4, 6), (4, 7), (2, 7)], close=True, dxfattribs={"layer": extra_layer or "FURNITURE"})
    msp.add_lwpolyline([(6, 6), (7, 6), (7, 7)], format="xyb", dxfattribs={"layer": "FURNITURE"})  # an open arc-less line
    doc.saveas(path)
    return path


def test_walls_drawn_as_lines_give_their_outer_face(tmp_path):
    src = walls_as_lines(tmp_path / "walls.dxf")
    cands, k = list_candidates(src)
    faces = [c for c in cands if "outer face" in c.kind]
    assert faces and k == 1.0
    outline = read_outline(src)
    assert "outer face" in outline.source
    assert Polygon(outline.ring).symmetric_difference(Polygon(FLAT)).area < 0.05   # the door's gap bridged


def test_a_polyline_with_an_arc_elsewhere_does_not_stop_the_read(tmp_path):
    src = walls_as_lines(tmp_path / "arc.dxf")
    doc = ezdxf.readfile(src)
    doc.modelspace().add_lwpolyline([(8, 6, 0.5), (9, 6, 0), (9, 7, 0)], format="xyb", close=True,
                                    dxfattribs={"layer": "FURNITURE"})
    doc.saveas(src)
    assert Polygon(read_outline(src).ring).area == pytest.approx(99, abs=0.5)


def test_the_outline_of_a_flats_size_is_chosen_and_others_by_pick(tmp_path):
    """A 2 m2 couch beside the flat's outline: the flat is the default, the couch by --pick (and
    then refused as furniture), a number beyond the list refused with the count."""
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    msp.add_lwpolyline([(2, 6), (4, 6), (4, 7), (2, 7)], close=True)
    msp.add_lwpolyline(FLAT, close=True)
    msp.add_line((3, 0), (4, 0), dxfattribs={"layer": "DOOR"})
    doc.saveas(tmp_path / "two.dxf")
    assert Polygon(read_outline(tmp_path / "two.dxf").ring).area == pytest.approx(99)
    assert Polygon(read_outline(tmp_path / "two.dxf", pick=0).ring).area == pytest.approx(2)
    with pytest.raises(OutlineError, match="a room or a piece of furniture"):
        fit(read_outline(tmp_path / "two.dxf", pick=0))
    with pytest.raises(OutlineError, match=r"--pick 7: the file offers 2 outline\(s\)"):
        read_outline(tmp_path / "two.dxf", pick=7)


def test_rooms_drawn_as_closed_polylines_are_joined_across_their_walls(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    msp = doc.modelspace()
    for room in ([(0, 0), (6, 0), (6, 9), (0, 9)], [(6.2, 0), (11, 0), (11, 4), (6.2, 4)], [(6.2, 4.2), (11, 4.2), (11, 9), (6.2, 9)]):
        msp.add_lwpolyline(room, close=True)
    doc.saveas(tmp_path / "rooms.dxf")
    outline = read_outline(tmp_path / "rooms.dxf")
    assert "joined across walls" in outline.source
    assert Polygon(outline.ring).symmetric_difference(Polygon(FLAT)).area < 0.01


def test_ifc_spaces_apart_by_a_wall_are_one_outline(tmp_path):
    ifc_with_spaces(tmp_path / "w.ifc", wall_m=0.2)
    outline = read_outline(tmp_path / "w.ifc")
    assert "IfcSpaces joined across walls" in outline.source
    assert back_in_file(fit(outline)).hausdorff_distance(source_polygon(0.001)) < SNAP_M / 0.001


CUBICASA = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 1200 1000"><g class="Model"><g class="Floorplan">
 <g class="Space LivingRoom"><polygon points="100,100 700,100 700,550 100,550"/>
   <g class="SpaceDimensionsLabel"><text>LIVING</text><text>6.00 m x 4.50 m</text></g></g>
 <g class="Space Bedroom"><polygon points="720,100 1000,100 1000,550 720,550"/>
   <g class="SpaceDimensionsLabel"><text>2.80 m x 4.50 m</text></g></g>
 <g class="Space Bath"><polygon points="100,570 400,570 400,900 100,900"/>
   <g class="SpaceDimensionsLabel"><text>3.30 m x 3.00 m</text></g></g>
 <g class="Space Kitchen"><polygon points="420,570 1000,570 1000,900 420,900"/></g>
 <g class="Space Outdoor"><polygon points="1020,100 1150,100 1150,900 1020,900"/></g>
 <g class="Wall"><polygon points="90,90 1010,90 1010,100 90,100"/></g>
</g></g></svg>"""


def test_a_cubicasa_svg_gives_its_spaces_joined_at_the_scale_of_its_labels(tmp_path):
    (tmp_path / "model.svg").write_text(CUBICASA)
    outline = read_outline(tmp_path / "model.svg")
    assert "Space polygons joined" in outline.source and outline.unit_m == pytest.approx(0.01)
    assert any("dimension labels" in n for n in outline.notes)
    box = Polygon(outline.ring).bounds
    assert (box[2] - box[0]) * outline.unit_m == pytest.approx(9.0, abs=0.05)    # the outdoor space left out


def test_an_svg_on_paper_at_a_stated_scale(tmp_path):
    (tmp_path / "p.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="160mm" height="120mm" '
                                    'viewBox="0 0 160 120" data-scale="1:100"><rect id="boundary" x="10" y="10" '
                                    'width="110" height="90"/><line id="door" x1="40" y1="100" x2="50" y2="100"/></svg>')
    outline = read_outline(tmp_path / "p.svg")
    assert outline.unit_m == pytest.approx(0.1) and "1:100" in outline.notes[0]
    assert Polygon(outline.ring).area * outline.unit_m ** 2 == pytest.approx(99)


def test_an_svg_with_no_unit_takes_its_scale_from_its_door_swings(tmp_path):
    swings = "".join(f'<path d="M {x},500 a 85,85 0 0 1 85,85"/>' for x in (100, 300, 500))
    (tmp_path / "s.svg").write_text(f'<svg xmlns="http://www.w3.org/2000/svg"><rect id="boundary" x="0" y="0" '
                                    f'width="1100" height="900"/>{swings}<path d="M 0,0 a 5,5 0 0 1 5,5 a 5,5 0 0 1 5,5 '
                                    'a 5,5 0 0 1 5,5"/></svg>')
    outline = read_outline(tmp_path / "s.svg")
    assert outline.unit_m == pytest.approx(0.01) and "3 door swings" in outline.notes[0]
    (tmp_path / "n.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg"><rect id="boundary" width="1100" '
                                    'height="900"/></svg>')
    with pytest.raises(OutlineError, match="give --scale"):
        read_outline(tmp_path / "n.svg")


def test_an_indoor_map_of_units_and_openings(tmp_path):
    """IMDF style: the flat's rooms are unit features apart by their walls, the openings are
    LineStrings; the one on the flat's outline is its front door."""
    rooms = [[(0, 0), (6, 0), (6, 9), (0, 9)], [(6.2, 0), (11, 0), (11, 9), (6.2, 9)]]
    feats = [{"type": "Feature", "feature_type": "unit", "id": f"u{i}", "properties": {"category": "room"},
              "geometry": {"type": "Polygon", "coordinates": [[list(p) for p in r + r[:1]]]}} for i, r in enumerate(rooms)]
    feats += [{"type": "Feature", "feature_type": "opening", "id": f"o{i}", "properties": {"category": "pedestrian"},
               "geometry": {"type": "LineString", "coordinates": line}}
              for i, line in enumerate([[[6, 4], [6.2, 4]], [[2, 0], [3, 0]]])]
    (tmp_path / "unit.geojson").write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    outline = read_outline(tmp_path / "unit.geojson")
    assert "joined across walls" in outline.source
    assert outline.door == ((2, 0), (3, 0)) and outline.door_problem is None


def test_the_candidates_choice():
    square = lambda s: tuple((x * s, y * s) for x, y in FLAT)  # noqa: E731
    cands = [Candidate("a", "one", square(0.2)), Candidate("b", "two", square(1.0)), Candidate("c", "three", square(1.0))]
    with pytest.raises(OutlineError, match="2 outlines could be the flat.*--pick N"):
        choose(cands, "outline", 1.0)
    assert choose(cands, "outline", 1.0, layer="THREE")[0] == 2
    with pytest.raises(OutlineError, match="no outline named 'four'; the names are: one, three, two"):
        choose(cands, "outline", 1.0, layer="four")


def test_arcs_as_chords():
    pts = shapes.bulge_points((0, 0), (2, 0), 1.0) + [(2, 0)]      # a bulge of 1: a half circle, counter-clockwise
    assert min(y for _, y in pts) == pytest.approx(-1, abs=1e-9) and all(math.dist(p, (1, 0)) == pytest.approx(1) for p in pts)
    quarter = shapes.arc_points((0, 0), 2.0, 0, 90)
    assert quarter[0] == pytest.approx((2, 0)) and quarter[-1] == pytest.approx((0, 2), abs=1e-9)


def test_design_list_numbers_and_draws_the_candidates_without_torch(tmp_path):
    src = walls_as_lines(tmp_path / "walls.dxf")
    code = ("import sys; from ergoshort.apps.cli import main; "
            f"rc = main(['design', {str(src)!r}, '--list', '--out', {str(tmp_path / 'o')!r}]); print(rc, 'torch' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split()[-2:] == ["0", "False"], done.stdout + done.stderr
    assert "[0] closed polyline 'FURNITURE'" in done.stdout and "outer face" in done.stdout
    assert (tmp_path / "o" / "walls-candidates.png").stat().st_size > 10_000


def test_design_plans_a_line_drawing_with_a_door_proposed(tmp_path, capsys):
    src = walls_as_lines(tmp_path / "walls.dxf")
    assert main(["design", str(src), "--out", str(tmp_path / "o"), "--samples", "2", "--plans", "1"]) == 0
    assert "the front door is proposed on edge" in capsys.readouterr().err
    assert (tmp_path / "o" / "walls-1.dxf").exists()


def two_flats_ifc(path):
    """A storey of two 9 x 8 m flats of two rooms each, a 0.3 m party wall between them (closer
    than rooms of one flat may be apart), each flat an IfcZone."""
    import importlib
    api = pytest.importorskip("ifcopenshell.api")
    import ifcopenshell
    for sub in ("root", "unit", "context", "aggregate", "profile", "geometry", "group"):
        importlib.import_module(f"ifcopenshell.api.{sub}")
    m = ifcopenshell.file(schema="IFC4")
    project = api.root.create_entity(m, ifc_class="IfcProject", name="duplex")
    api.unit.assign_unit(m, units=[api.unit.add_si_unit(m, unit_type="LENGTHUNIT")])
    body = api.context.add_context(m, context_type="Model")
    body = api.context.add_context(m, context_type="Model", context_identifier="Body", target_view="MODEL_VIEW", parent=body)
    storey = api.root.create_entity(m, ifc_class="IfcBuildingStorey", name="level 1")
    api.aggregate.assign_object(m, products=[storey], relating_object=project)
    api.geometry.edit_object_placement(m, product=storey)
    for unit, x0 in (("flat A", 0.0), ("flat B", 9.3)):
        zone = api.root.create_entity(m, ifc_class="IfcZone", name=unit)
        rooms = []
        for k, (a, b) in enumerate(((0, 4.9), (5.1, 9.0))):
            space = api.root.create_entity(m, ifc_class="IfcSpace", name=f"{unit} room {k}")
            api.geometry.edit_object_placement(m, product=space)
            ring = [(x0 + a, 0.0), (x0 + b, 0.0), (x0 + b, 8.0), (x0 + a, 8.0)]
            profile = api.profile.add_arbitrary_profile(m, profile=ring + ring[:1])
            api.geometry.assign_representation(m, product=space, representation=api.geometry.add_profile_representation(
                m, context=body, profile=profile, depth=2.6))
            api.aggregate.assign_object(m, products=[space], relating_object=storey)
            rooms.append(space)
        api.group.assign_group(m, products=rooms, group=zone)
    m.write(str(path))
    return path


def test_one_flat_of_a_storey_by_its_ifczone(tmp_path):
    src = two_flats_ifc(tmp_path / "duplex.ifc")
    with pytest.raises(OutlineError, match="2 storey outlines could be the flat.*flat A.*flat B"):
        read_outline(src)
    outline = read_outline(src, layer="flat B")
    assert "IfcZone" in outline.source
    assert Polygon(outline.ring).symmetric_difference(Polygon([(9.3, 0), (18.3, 0), (18.3, 8), (9.3, 8)])).area < 0.01


def test_a_dxf_written_from_an_svg_looks_as_the_svg_does(tmp_path):
    """SVG's y runs down, DXF's up: the plans of an L drawn with its notch at the top right of
    the SVG have it at the top right in the DXF too (y flipped, not mirrored)."""
    from ergoshort.io.export import export_plans
    notch_top_right = "0,0 6,0 6,4 11,4 11,9 0,9"        # y down: the notch (x 6-11, y 0-4) at the top
    (tmp_path / "l.svg").write_text(f'<svg xmlns="http://www.w3.org/2000/svg" data-units="m"><polygon id="boundary" '
                                    f'points="{notch_top_right}"/><line id="door" x1="2" y1="9" x2="3" y2="9"/></svg>')
    fitted = fit(read_outline(tmp_path / "l.svg"))
    f = export_plans([fitted.prompt], tmp_path / "out", "dxf", frame=fitted.frame)[0]
    ring = next(e for e in ezdxf.readfile(f).modelspace().query("LWPOLYLINE") if e.dxf.layer.upper() == "BOUNDARY")
    poly = Polygon(list(ring.get_points("xy")))
    x0, y0, x1, y1 = poly.bounds
    top_right = Polygon([(x0 + 6.5, y1 - 3.5), (x1, y1 - 3.5), (x1, y1), (x0 + 6.5, y1)])
    assert poly.intersection(top_right).area < 0.1 and poly.area == pytest.approx(79, abs=1)
