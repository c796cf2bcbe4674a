"""Plans the project makes itself, and where each notebook's plans come from."""
import json
from pathlib import Path

import pytest

from ergoshort.core import paths
from ergoshort.evaluation.metrics import evaluate
from ergoshort.apps.samples import NoPlans, notebook_plans, tiled_plans


def test_tiled_plans_are_valid_full_tilings_with_the_required_rooms():
    plans = tiled_plans(48, seed=2)
    t = evaluate(plans)
    assert t.plans == 48 and t.validity == 100 and t.fully_covered == 100 and t.no_overlap == 100
    assert t.required_rooms_pct == 100
    assert len({p.boundary for p in plans}) > 24          # the outlines in their rotations and mirrors
    assert tiled_plans(5, seed=2) == plans[:5]             # seeded


def test_without_rplan_notebooks_get_labelled_project_plans(monkeypatch, tmp_path):
    monkeypatch.setattr(paths, "prepared_data", lambda: None)
    monkeypatch.setattr(paths, "rplan_source", lambda: None)
    plans, note = notebook_plans("test", 12, smoke=True)
    assert len(plans) == 12 and note.startswith("RPLAN NOT FOUND") and "not results" in note
    with pytest.raises(NoPlans, match="make data"):
        notebook_plans("test", 12, smoke=False, publish=True)


def test_a_prepared_split_is_used_as_it_is(monkeypatch, tmp_path):
    from ergoshort.core.plan import write_jsonl
    write_jsonl(tmp_path / "test.jsonl", tiled_plans(7))
    monkeypatch.setattr(paths, "prepared_data", lambda: tmp_path)
    plans, note = notebook_plans("test", None, smoke=False, publish=True)
    assert len(plans) == 7 and note.startswith("real RPLAN") and "test split" in note


def test_only_publishing_runs_write_figures():
    assert paths.figure_dir(smoke=False, publish=True) == paths.FIGURES
    assert paths.figure_dir(smoke=True) != paths.FIGURES and paths.figure_dir(smoke=False) != paths.FIGURES
    with pytest.raises(ValueError):
        paths.figure_dir(smoke=True, publish=True)


def test_a_large_or_whole_split_prepares_every_split_once_and_a_small_sample_keeps_its_own(monkeypatch, tmp_path):
    """Without `make data`: the whole split, or a sample as costly as preparing everything, is
    prepared once into the data folder with two workers (where every notebook finds it); a small
    sample is converted into a folder of its own size, so two notebooks do not share one."""
    import data_prep.pipeline as pipeline
    from ergoshort.core.plan import write_jsonl
    calls = []

    def fake_prepare(source, out, limit=None, workers=1, progress=True, **_):
        calls.append((Path(out), limit, workers))
        Path(out).mkdir(parents=True, exist_ok=True)
        for split in paths.SPLITS:
            write_jsonl(Path(out) / f"{split}.jsonl", tiled_plans(9))
        (Path(out) / "manifest.json").write_text(json.dumps({"total": limit}))

    data = tmp_path / "data"
    monkeypatch.setattr(pipeline, "prepare", fake_prepare)
    (tmp_path / "rplan.zip").write_bytes(b"")           # stands for RPLAN: prepare is faked
    monkeypatch.setattr(paths, "rplan_source", lambda: tmp_path / "rplan.zip")
    monkeypatch.setattr(paths, "data_folder", lambda: data)
    monkeypatch.setattr(paths, "prepared_data", lambda: data if (data / "test.jsonl").exists() else None)
    monkeypatch.setattr(paths, "BUILD", tmp_path / "build")
    assert len(pipeline.convert_sample("test", 3)) == 3
    assert len(pipeline.convert_sample("test", 4)) == 4
    assert calls == [(tmp_path / "build" / "sample" / "60", 60, 1), (tmp_path / "build" / "sample" / "80", 80, 1)]
    plans, note = notebook_plans("test", None, smoke=False)
    assert len(plans) == 9 and calls[-1] == (data, None, 2) and "prepared now" in note
    pipeline.convert_sample("valid", 2000)
    assert len(calls) == 3          # prepared once: every later large request reads it
