"""The corpus of real drawings (tests/corpus/drawings.json): every entry is planned or refused as
its expectation says, a refusal in one line before the model loads, a plan overlaying its source."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from ergoshort.core.paths import drawings_folder

MANIFEST = json.loads((Path(__file__).parent / "corpus" / "drawings.json").read_text(encoding="utf-8"))["drawings"]
FOLDER = drawings_folder()


def test_the_corpus_spans_sources_and_formats():
    files = {e["file"]: e for e in MANIFEST}
    assert len(files) >= 15
    assert len({e["source"]["repo"].split("/")[0] for e in files.values()}) >= 4
    assert {e["format"] for e in files.values()} == {"dxf", "geojson", "svg", "ifc"}
    assert all(e["expect"] in ("planned", "refused") and (e["expect"] == "planned" or e["reason"]) for e in MANIFEST)
    assert all(len(e["source"]["commit"]) == 40 and e["licence"] for e in MANIFEST)


def _label(e):
    return f"{e['file']}" + (f"-layer-{e['layer']}" if e["layer"] else "") + (f"-pick-{e['pick']}" if e["pick"] is not None else "")


@pytest.fixture(scope="module")
def model():
    from ergoshort import load_pretrained
    return load_pretrained("ergo")


@pytest.mark.parametrize("entry", MANIFEST, ids=_label)
def test_a_real_drawing_is_planned_or_refused_as_expected(entry, model):
    path = FOLDER / entry["file"]
    if not path.is_file():
        pytest.skip(f"{path} absent: python tests/corpus/fetch.py fetches the corpus")
    from ergoshort.apps.design import Proposals, choose_door, fit_file
    from ergoshort.evaluation.metrics import plan_geometry
    from ergoshort.generation.generate import generate
    from ergoshort.io.fitting import OutlineError
    if entry["expect"] == "refused":
        with pytest.raises(OutlineError) as e:
            fit_file(path, entry["layer"], pick=entry["pick"], propose=True)
        line = str(e.value)
        assert entry["reason"] in line and "\n" not in line and len(line) <= 400, line
        return
    fitted = fit_file(path, entry["layer"], pick=entry["pick"], propose=True)
    if isinstance(fitted, Proposals):
        fitted, _ = choose_door(model, fitted)
    assert fitted.max_move_cm <= 10, fitted.report()
    plan = generate(model, [fitted.prompt], decoding="constrained", progress=False)[0].plan
    g = plan_geometry([plan])[0]
    assert g.valid and g.no_overlap and g.coverage >= 0.95, (g, fitted.report())

