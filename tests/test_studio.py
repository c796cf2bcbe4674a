"""The plan studio's logic (the widgets are driven in the browser test)."""
import pytest

from ergoshort.demo import demo_prompts
from ergoshort.studio import Studio, checks, door_on_edge, parse_vertices


def test_vertices_and_doors():
    b = parse_vertices("40,40; 200,40; 200,160; 40,160")
    assert b == ((40, 40), (200, 40), (200, 160), (40, 160))
    d = door_on_edge(b, 0)
    assert d.a == (113, 40) and d.b == (127, 40)                 # 14 units centred on the top edge
    assert door_on_edge(((0, 0), (10, 0), (10, 10), (0, 10)), 1).points == ((10, 0), (10, 10))   # short edge: all of it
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
    assert checks(again)["valid"] and checks(again)["no overlap"]
    assert checks(None) == {"parsed": False}


def test_export_needs_a_plan(tmp_path):
    studio = Studio(demo_prompts()[0])
    with pytest.raises(ValueError, match="generate a plan first"):
        studio.export(tmp_path)
    studio.generate("ergo", "constrained")
    files = studio.export(tmp_path)
    assert sorted(f.suffix for f in files) == [".dxf", ".geojson", ".ifc", ".svg"]
