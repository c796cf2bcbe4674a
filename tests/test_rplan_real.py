"""Checks on the real RPLAN data (skipped with a reason when it is absent)."""
import numpy as np
import pytest
from PIL import Image
from shapely.geometry import Polygon

from data_prep.readers import open_source, raw_to_categories
from data_prep.vectorize import vectorise
from ergoshort.core import tokens as tk
from ergoshort.evaluation.metrics import plan_geometry

pytestmark = pytest.mark.rplan


def test_plan_0_from_the_colour_zip_and_the_raw_png_gives_the_same_rooms(rplan_zip, rplan_raw0):
    src = open_source(rplan_zip)
    _, cat = src.load("image/0.png")
    colour = vectorise(cat, "0")
    raw = vectorise(raw_to_categories(np.asarray(Image.open(rplan_raw0))), "0")
    key = lambda p: sorted((int(r.type), Polygon(r.polygon).area) for r in p.rooms)
    a, b = key(colour), key(raw)
    assert [t for t, _ in a] == [t for t, _ in b]
    assert all(abs(x - y) <= 4 for (_, x), (_, y) in zip(a, b))
    assert colour.door == raw.door and len(colour.rooms) >= 5


def test_real_plans_tile_exactly_and_round_trip_through_tokens(real_plans):
    assert len(real_plans) > 380                     # of the first 400 RPLAN ids
    geo = plan_geometry(real_plans)
    assert all(g.valid and g.fully_covered and g.no_overlap for g in geo)
    for p in real_plans:
        assert tk.decode(tk.encode_ids(p), p.id) == p.replace(extra={})
        assert len(tk.encode_ids(p)) <= tk.CONTEXT_LENGTH
        assert Polygon(p.boundary).exterior.distance(p.door_segment()) == 0


@pytest.mark.rplan
def test_preparing_two_plans_forks_no_forty_workers(rplan_zip, tmp_path, monkeypatch):
    """Workers are capped by the cores and by the chunks of work there are to hand out."""
    import data_prep.pipeline as pipeline
    made = []

    class Pool:
        def __init__(self, workers, **kw):
            made.append(workers)
            raise RuntimeError("a pool was made")

    monkeypatch.setattr(pipeline, "ProcessPoolExecutor", Pool)
    pipeline.prepare(rplan_zip, tmp_path / "d", limit=2, workers=40, progress=False)
    assert made == [] and (tmp_path / "d" / "manifest.json").exists()
