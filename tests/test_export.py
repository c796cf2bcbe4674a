"""Every export format read back with its own library: every room there, with its type, and its
area in m2 equal to the plan's shapely area (1e-6 relative)."""
import json
import random
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from shapely.geometry import Polygon, shape

from ergoshort.io.export import (FORMATS, ExportError, Frame, export_plans, layer_name, parse_scale,
                                 to_geojson, type_name)
from ergoshort.core.plan import GRID, METRES_PER_UNIT, RoomType, write_jsonl
from synthetic import guillotine_plan, l_shaped_plan

ezdxf = pytest.importorskip("ezdxf", reason="the export extra (ezdxf) is not installed")
ifcopenshell = pytest.importorskip("ifcopenshell", reason="the export extra (ifcopenshell) is not installed")

SVG_NS = {"s": "http://www.w3.org/2000/svg"}


def expected(plan, scale=METRES_PER_UNIT):
    return [(type_name(r.type), p.area * scale * scale) for r, p in zip(plan.rooms, plan.room_polygons())]


def close(a, b):
    return abs(a - b) <= 1e-6 * max(abs(b), 1e-12)


def read_svg(path):
    root = ET.parse(path).getroot()
    out = []
    for el in root.iterfind(".//s:polygon[@class='room']", SVG_NS):
        pts = [tuple(map(float, xy.split(","))) for xy in el.get("points").split()]
        out.append((el.get("data-type"), Polygon(pts).area, float(el.get("data-area-m2"))))
    return out


def read_geojson(path):
    fc = json.loads(path.read_text())
    assert fc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in fc["features"]]
    assert kinds.count("boundary") == 1 and kinds.count("door") == 1
    return [(f["properties"]["type"], shape(f["geometry"]).area, f["properties"]["area_m2"])
            for f in fc["features"] if f["properties"]["kind"] == "room"]


def read_dxf(path):
    doc = ezdxf.readfile(path)
    assert doc.units == ezdxf.units.M
    by_layer = {layer_name(t): type_name(t) for t in RoomType}
    msp = doc.modelspace()
    rooms = [(by_layer[e.dxf.layer], Polygon([p[:2] for p in e.get_points()]).area)
             for e in msp.query("LWPOLYLINE") if e.dxf.layer in by_layer and e.closed]
    assert len(msp.query("LWPOLYLINE[layer=='BOUNDARY']")) == 1 and len(msp.query("LINE[layer=='DOOR']")) == 1
    labels = [e.dxf.text for e in msp.query("TEXT")]
    assert len(labels) == len(rooms)
    return [(t, a, a) for t, a in rooms]


def read_ifc(path):
    import ifcopenshell.util.element as ue
    m = ifcopenshell.open(str(path))
    assert m.schema == "IFC4"
    length = [u for u in m.by_type("IfcSIUnit") if u.UnitType == "LENGTHUNIT"]
    assert len(length) == 1 and length[0].Prefix is None  # metres, not millimetres
    assert len(m.by_type("IfcBuildingStorey")) == 1
    names = [d.Name for d in m.by_type("IfcDoor")]      # the front door, then the interior doors
    assert names[0] == "front door" and all(n.startswith("interior door: ") for n in names[1:])
    out = []
    for s in sorted(m.by_type("IfcSpace"), key=lambda s: int(s.Name.split()[-1])):
        solid = s.Representation.Representations[0].Items[0]
        pts = solid.SweptArea.OuterCurve.Points.CoordList  # IfcIndexedPolyCurve over a point list
        qto = ue.get_psets(s)["Qto_SpaceBaseQuantities"]
        out.append((s.ObjectType, Polygon(pts).area, qto["NetFloorArea"]))
    return out


READERS = {"svg": read_svg, "geojson": read_geojson, "dxf": read_dxf, "ifc": read_ifc}


def plans():
    return [l_shaped_plan("L"), *(guillotine_plan(random.Random(s), n_rooms=6, pid=f"g{s}") for s in range(3))]


@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_rooms_types_and_areas(tmp_path, fmt):
    ps = plans()
    files = export_plans(ps, tmp_path, fmt)
    assert [f.name for f in files] == [f"{p.id}.{'geojson' if fmt == 'geojson' else fmt}" for p in ps]
    for plan, f in zip(ps, files):
        got = READERS[fmt](f)
        want = expected(plan)
        assert [g[0] for g in got] == [w[0] for w in want]
        for (_, geom_area, recorded), (_, area) in zip(got, want):
            assert close(geom_area, area) and close(recorded, area)


def test_scale_is_applied(tmp_path):
    plan = l_shaped_plan()
    f = export_plans([plan], tmp_path, "geojson", scale=parse_scale("1/10"))[0]
    got = read_geojson(f)
    assert all(close(g[1], w[1]) for g, w in zip(got, expected(plan, 0.1)))


def test_y_points_up_and_rings_are_counter_clockwise():
    plan = l_shaped_plan()
    f = Frame()
    assert f.point((0, 0)) == (0.0, GRID * METRES_PER_UNIT) and f.point((0, GRID))[1] == 0.0
    for feat in to_geojson(plan)["features"]:
        if feat["geometry"]["type"] == "Polygon":
            assert Polygon(feat["geometry"]["coordinates"][0]).exterior.is_ccw
    # the bathroom is at the top of the grid (small y): highest Y in the exported frame
    rooms = [ft for ft in to_geojson(plan)["features"] if ft["properties"]["kind"] == "room"]
    tops = {ft["properties"]["type"]: max(y for _, y in ft["geometry"]["coordinates"][0]) for ft in rooms}
    assert tops["bathroom"] > tops["kitchen"]


def test_existing_files_refused_unless_forced(tmp_path):
    ps = plans()
    export_plans(ps, tmp_path, "svg")
    before = (tmp_path / "L.svg").read_text()
    (tmp_path / "L.svg").write_text("mine")
    with pytest.raises(ExportError, match="exists"):
        export_plans(ps, tmp_path, "svg")
    assert (tmp_path / "L.svg").read_text() == "mine"
    export_plans(ps, tmp_path, "svg", force=True)
    assert (tmp_path / "L.svg").read_text() == before


def test_ids_become_safe_unique_file_names(tmp_path):
    a, b = l_shaped_plan("../../etc/x"), l_shaped_plan("../../etc/x")
    files = export_plans([a, b], tmp_path, "svg")
    assert [f.name for f in files] == ["etc_x.svg", "etc_x-2.svg"] and all(f.parent == tmp_path for f in files)


def test_cli_all_formats_skips_unparsable_lines(tmp_path):
    src = write_jsonl(tmp_path / "p.jsonl", [*plans(), {"id": "bad1", "error": "missing_eos"}])
    with open(src, "a") as f:
        f.write("{not json\n")
    cmd = [sys.executable, "-m", "ergoshort", "export-plan", str(src), "--format", "all", "--out", str(tmp_path / "o")]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "skipped 2 unparsable plans: bad1, line 6" in r.stderr
    for fmt in FORMATS:
        assert len(list((tmp_path / "o" / fmt).iterdir())) == 4
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("error: ") and "--force" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run(cmd[:-4] + ["--format", "svg", "--out", str(tmp_path / "s"), "--scale-m", "x"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--scale-m" in r.stderr


@pytest.mark.rplan
def test_real_plans_round_trip(real_plans, tmp_path):
    sample = real_plans[:40]
    for fmt in FORMATS:
        files = export_plans(sample, tmp_path / fmt, fmt)
        for plan, f in zip(sample, files):
            got = READERS[fmt](f)
            assert [g[0] for g in got] == [w[0] for w in expected(plan)]
            assert all(close(g[1], w[1]) and close(g[2], w[1]) for g, w in zip(got, expected(plan)))


def test_an_id_with_control_characters_still_makes_well_formed_svg():
    from dataclasses import replace

    from ergoshort.io.export import to_svg
    plan = replace(l_shaped_plan("x"), id="flat\x00\x1b[31m 7")
    root = ET.fromstring(to_svg(plan, Frame(METRES_PER_UNIT)))
    assert root.find("{http://www.w3.org/2000/svg}title").text == "flat[31m 7"
