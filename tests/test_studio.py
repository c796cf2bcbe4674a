"""The plan studio's logic (the widgets are driven in the browser test)."""
import pytest

from ergoshort.apps.demo import demo_prompts
from ergoshort.apps.studio import Studio, checks, door_on_edge, parse_vertices, rooms_html


def test_vertices_and_doors():
    b = parse_vertices("40,40; 200,40; 200,160; 40,160")
    assert b == ((40, 40), (200, 40), (200, 160), (40, 160))
    d = door_on_edge(b, 0)
    assert d.a == (113, 40) and d.b == (127, 40)                 # 14 units centred on the top edge
    assert door_on_edge(((0, 0), (10, 0), (10, 10), (0, 10)), 1).points == ((10, 0), (10, 10))   # short edge: all of it
    with pytest.raises(ValueError, match="door edge 4: the outline has edges 0 to 3"):
        door_on_edge(((0, 0), (10, 0), (10, 10), (0, 10)), 4)          # no silent wrap to edge 0
    for bad, words in (("40,40; 200,40", "at least 4"), ("40,40; 300,40; 1,1; 2,2", "0..255"), ("a,b; 1,1; 2,2; 3,3", "whole")):
        with pytest.raises(ValueError, match=words):
            parse_vertices(bad)


def test_generate_lock_and_regenerate_keep_the_locked_rooms():
    studio = Studio(demo_prompts()[1])
    plan = studio.generate("ergo", "constrained", seed=0)
    assert plan is not None and checks(plan)["valid"] and checks(plan)["no overlap"]
    locked = [0, 2]
    again = studio.generate("ce", "constrained", seed=1, keep=locked)
    assert again.rooms[:2] == tuple(plan.rooms[i] for i in locked)
    assert studio.locked == 2 and "(locked, was 2)" in rooms_html(again, locked).splitlines()[1]
    fig = studio.figure()           # before | after | checks: the kept rooms hatched in both
    before, after = fig.axes[0], fig.axes[1]
    assert before.get_title().startswith("before: rooms 0, 2 locked")
    for ax, rooms in ((before, [plan.rooms[i] for i in locked]), (after, again.rooms[:2])):
        hatched = [tuple(map(tuple, p.get_xy()[:-1])) for p in ax.patches if p.get_hatch() == "///"]
        assert hatched == [tuple(map(tuple, r.polygon)) for r in rooms]
    assert {"\n\n0 -> 0", "\n\n2 -> 1"} <= {t.get_text() for t in before.texts}
    assert checks(again)["valid"] and checks(again)["no overlap"]
    assert checks(None) == {"parsed": False}


def test_export_needs_a_plan(tmp_path):
    studio = Studio(demo_prompts()[0])
    with pytest.raises(ValueError, match="generate a plan first"):
        studio.export(tmp_path)
    studio.generate("ergo", "constrained")
    files = studio.export(tmp_path)
    assert sorted(f.suffix for f in files) == [".dxf", ".geojson", ".ifc", ".svg"]


def test_an_outline_from_a_drawing_is_fitted_and_exported_in_its_frame(tmp_path):
    """A DXF in millimetres far from the origin: the studio's prompt is the fitted outline, the
    figure has the fit panel, and the exported DXF overlays the drawing."""
    ezdxf = pytest.importorskip("ezdxf", reason="the export extra (ezdxf) is not installed")
    from shapely.geometry import Polygon
    ring = [(5e6 + x * 1000, 7e6 + y * 1000) for x, y in [(0, 0), (10, 0), (10, 8), (0, 8)]]
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.MM
    doc.modelspace().add_lwpolyline(ring, close=True)
    doc.modelspace().add_line((5e6 + 4000, 7e6), (5e6 + 5000, 7e6), dxfattribs={"layer": "door"})
    doc.saveas(tmp_path / "flat.dxf")
    studio = Studio.from_file(tmp_path / "flat.dxf")
    assert studio.prompt.id == "flat" and studio.fit.frame.unit == "mm"
    assert len(studio.figure().axes) == 3
    studio.generate("ce", "constrained")
    (dxf,) = studio.export(tmp_path / "out", formats=("dxf",))
    got = ezdxf.readfile(dxf).modelspace().query("LWPOLYLINE[layer=='BOUNDARY']")[0]
    assert Polygon([p[:2] for p in got.get_points()]).hausdorff_distance(Polygon(ring)) < 50    # mm
    with open(tmp_path / "flat.dxf", "rb") as f:
        again = studio.use_upload("../evil name.dxf", f.read(), folder=tmp_path / "up")
    assert again.prompt.boundary == studio.prompt.boundary and studio.plan is None
    assert (tmp_path / "up" / "evil_name.dxf").is_file()


def test_the_programme_field_stays_visible_when_the_vertices_box_is_hidden():
    pytest.importorskip("ipywidgets")
    from ergoshort.apps.studio import _controls
    prompts = {p.id: p for p in demo_prompts()}
    ui = _controls(Studio(demo_prompts()[0]), prompts, "ergo", "constrained", 1, "", 0)
    ui["vertices"].layout.display = "none"          # what a chosen outline does to the vertices box
    assert ui["programme"].layout.display != "none"


class _Handle:
    """Stands in for the notebook's display handle: keeps the last figure drawn."""
    figure = None

    def update(self, fig):
        self.figure = fig


BAD_UPLOADS = {
    "geometry-a-list.geojson": b'{"type": "Feature", "geometry": [1, 2], "properties": {}}',
    "units-a-list.geojson": b'{"type": "Polygon", "units": ["m"], "coordinates": [[[0,0],[9,0],[9,8],[0,8]]]}',
    "nan-door.svg": (b'<svg xmlns="http://www.w3.org/2000/svg" data-units="m"><polygon id="boundary" '
                     b'points="0,0 9,0 9,8 0,8"/><line id="door" x1="nan" y1="0" x2="1" y2="0"/></svg>'),
    "dangling-path.svg": b'<svg xmlns="http://www.w3.org/2000/svg" data-units="m"><path d="M0,0 L10"/></svg>',
    "strings.geojson": b'{"type": "Polygon", "coordinates": [[["0","0"],["9","0"],["9","8"],["0","8"]]]}',
}


def _panel(tmp_path, monkeypatch):
    pytest.importorskip("ipywidgets")
    from ergoshort.core import paths
    from ergoshort.apps.studio import TYPED, StudioPanel
    monkeypatch.setattr(paths, "BUILD", tmp_path)          # the uploads' folder
    prompts = {p.id: p for p in demo_prompts()}
    panel = StudioPanel(Studio(demo_prompts()[0]), prompts, tmp_path / "exports", "ce", "constrained", 1, "", 0)
    panel.handle = _Handle()
    return panel, TYPED


def test_every_bad_upload_changes_only_the_status_line(tmp_path, monkeypatch):
    """Each refused drawing leaves the prompt, the plan, the outline choice and the buttons as
    they were, says why in one line, and a later Generate works."""
    panel, _ = _panel(tmp_path, monkeypatch)
    panel.run()
    before = (panel.studio.prompt, panel.studio.plan, panel.ui["outline"].value, list(panel.ui["outline"].options))
    assert before[1] is not None
    for name, content in BAD_UPLOADS.items():
        panel.on_upload({"new": [{"name": name, "content": content}]})
        status = panel.status.value
        assert status.startswith("<b>outline refused</b>") and "\n" not in status, (name, status)
        assert "Error:" not in status, (name, status)          # a reason, not an exception's type
        now = (panel.studio.prompt, panel.studio.plan, panel.ui["outline"].value, list(panel.ui["outline"].options))
        assert now == before, name
        assert not any(b.disabled for b in panel.buttons)
    panel.run()
    assert panel.studio.plan is not None and "error" not in panel.status.value


def test_a_bad_typed_outline_clears_the_plan_and_names_the_reason(tmp_path, monkeypatch):
    """Typed vertices that make no outline: the status says why, the figure shows no plan (the
    old one is not this outline's), and Export refuses rather than writing it under a new name."""
    panel, typed = _panel(tmp_path, monkeypatch)
    panel.run()
    assert panel.studio.plan is not None
    panel.ui["outline"].value = typed
    panel.ui["vertices"].value = "0,0; 0,0; 0,0; 0,0"
    panel.run()
    assert panel.status.value.startswith("<b>error</b>") and panel.studio.plan is None
    assert "unparsable" not in panel.handle.figure.axes[0].get_title()
    panel.export(None)
    assert panel.status.value.startswith("<b>export failed</b>") and not (tmp_path / "exports").exists()
    panel.ui["vertices"].value = "40,40; 200,40; 200,160; 40,160"
    panel.run()
    assert panel.studio.plan is not None and panel.studio.prompt.id == "typed-vertices"


def test_the_figure_names_each_room_with_its_area():
    from ergoshort.core.plan import METRES_PER_UNIT
    studio = Studio(demo_prompts()[1])
    plan = studio.generate("ce", "constrained")
    texts = {t.get_text() for t in studio.figure().axes[0].texts}
    for i, (room, poly) in enumerate(zip(plan.rooms, plan.room_polygons())):
        name = room.type.label.replace(" room", "")
        assert f"{i} {name}\n{poly.area * METRES_PER_UNIT ** 2:.1f} m²" in texts, (i, name)


def test_export_links_carry_the_files_themselves(tmp_path, monkeypatch):
    """The export's status line links each exported file for download, the file's bytes inside
    the link (the export folder lies outside JupyterLab's root)."""
    import base64
    import re
    pytest.importorskip("ezdxf", reason="the export extra (ezdxf) is not installed")
    panel, _ = _panel(tmp_path, monkeypatch)
    panel.run()
    panel.export(None)
    links = re.findall(r'<a download="([^"]+)" href="data:[^;]+;base64,([^"]+)">', panel.status.value)
    exported = sorted((tmp_path / "exports").rglob("*.*"))
    assert len(links) == len(exported) == 4
    for name, data in links:
        (path,) = [p for p in exported if p.name == name]
        assert base64.b64decode(data) == path.read_bytes()


def test_long_work_shows_its_draws_and_stop_keeps_the_plan_before(tmp_path, monkeypatch):
    """Best of 8 says which draw it is on; Stop (asked between draws) ends the run, keeps the plan
    shown before and frees the buttons; the next Generate works."""
    import threading
    panel, _ = _panel(tmp_path, monkeypatch)
    panel.run()
    before = panel.studio.plan
    panel.ui["samples"].value = 8
    seen = []
    real = panel.progress

    def watching(what, draws):
        ask = real(what, draws)

        def keep_going(done):
            going = ask(done)
            seen.append((done, panel.status.value, panel.stop.disabled, panel.buttons[0].disabled))
            if done == 2:
                panel.ask_to_stop()
            return going
        return keep_going
    panel.progress = watching
    worker = threading.Thread(target=panel.run)         # as the Generate button starts it
    worker.start()
    worker.join(120)
    assert [d for d, *_ in seen] == [1, 2, 3] and "draw 1 of 8" in seen[0][1]        # stopped at the next draw
    assert all(not stop_off and generate_off for _, _, stop_off, generate_off in seen)   # Stop works, Generate waits
    assert panel.status.value.startswith("<b>stopped</b>") and panel.studio.plan is before
    assert panel.stop.disabled and not panel.buttons[0].disabled
    panel.progress = real
    panel.run()
    assert panel.studio.plan is not None and "stopped" not in panel.status.value


def test_an_upload_offering_two_flats_is_fitted_once_one_is_named(tmp_path, monkeypatch):
    """A drawing of two flat-sized outlines: refused with both listed, then fitted to the one
    the "which outline" field names by its number."""
    ezdxf = pytest.importorskip("ezdxf")
    panel, _ = _panel(tmp_path, monkeypatch)
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    for x0 in (0, 20):
        doc.modelspace().add_lwpolyline([(x0, 0), (x0 + 10, 0), (x0 + 10, 8), (x0, 8)], close=True)
    doc.modelspace().add_line((23, 0), (24, 0), dxfattribs={"layer": "DOOR"})
    doc.saveas(tmp_path / "two.dxf")
    content = (tmp_path / "two.dxf").read_bytes()
    panel.on_upload({"new": [{"name": "two.dxf", "content": content}]})
    assert "2 outlines could be the flat" in panel.status.value and "--pick" in panel.status.value
    panel.fit_ui["which outline"].value = "1"
    panel.on_upload({"new": [{"name": "two.dxf", "content": content}]})
    assert panel.ui["outline"].value == "uploaded: two.dxf"
    xs = [panel.studio.fit.frame.point(p)[0] for p in panel.studio.prompt.boundary]
    assert min(xs) == pytest.approx(20, abs=0.1)          # the second flat, where the door is


def test_an_upload_with_no_door_gets_one_proposed_and_said(tmp_path, monkeypatch):
    """A drawing with no front door: the studio proposes one as design does and says where in
    the fitting report, rather than refusing the upload."""
    ezdxf = pytest.importorskip("ezdxf")
    panel, _ = _panel(tmp_path, monkeypatch)
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    doc.modelspace().add_lwpolyline([(0, 0), (11, 0), (11, 9), (0, 9)], close=True)
    doc.saveas(tmp_path / "nodoor.dxf")
    panel.on_upload({"new": [{"name": "nodoor.dxf", "content": (tmp_path / "nodoor.dxf").read_bytes()}]})
    assert panel.ui["outline"].value == "uploaded: nodoor.dxf", panel.status.value
    assert "the front door is proposed on edge" in panel.studio.fit.report()
    assert panel.studio.prompt.door is not None
