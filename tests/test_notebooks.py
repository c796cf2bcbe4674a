"""Notebook hygiene: a `parameters` cell with `smoke: bool = False` and a comment per knob, and
the py:percent source survives a round trip through .ipynb, and a save from JupyterLab leaves it
unchanged."""
import ast
import re
from pathlib import Path

import jupytext
import pytest

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("[0-9][0-9]_*.py"))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 3


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_parameters_cell(path):
    nb = jupytext.read(path)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", []), "the first code cell must be tagged parameters"
    src = code[0].source
    assert re.search(r"^smoke: bool = False\s+#", src, re.M)
    assert re.search(r"^publish: bool = False\s+#", src, re.M), "make figures publishes through `publish`"
    for node in ast.parse(src).body:
        assert isinstance(node, ast.AnnAssign), f"only annotated assignments in the parameters cell: {ast.unparse(node)}"
    for line in src.splitlines():
        if line.strip():
            assert "#" in line, f"each parameter has a comment: {line!r}"
            assert not set("()=") & set(line.split("#", 1)[1]), f"papermill cannot parse ( ) = in comments: {line!r}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_pairing_round_trip(path):
    from jupytext.config import load_jupytext_config
    cfg = load_jupytext_config(str(path))        # the project's filters (notebooks/jupytext.toml)
    text = path.read_text()
    nb = jupytext.reads(text, fmt="py:percent")
    ipynb = jupytext.writes(nb, fmt="ipynb")
    back = jupytext.writes(jupytext.reads(ipynb, fmt="ipynb"), fmt="py:percent", config=cfg)
    assert back == text


def test_saving_in_jupyterlab_leaves_the_notebooks_as_they_are(tmp_path):
    """JupyterLab (`make lab`) serves notebooks/ through Jupytext's contents manager; a save after
    opening and running a notebook (a kernel adds language_info) must write the same bytes and no
    other file, so `git status` stays clean."""
    import asyncio
    import shutil

    from jupyter_server.services.contents.largefilemanager import AsyncLargeFileManager
    from jupytext.async_contentsmanager import build_async_jupytext_contents_manager_class
    shutil.copytree(NOTEBOOKS[0].parent, tmp_path / "notebooks")
    before = {p.name for p in (tmp_path / "notebooks").iterdir()}
    manager = build_async_jupytext_contents_manager_class(AsyncLargeFileManager)(root_dir=str(tmp_path / "notebooks"))

    async def open_run_save(name):
        model = await manager.get(name)
        assert model["type"] == "notebook"
        model["content"].metadata["language_info"] = {"name": "python", "version": "3.11.7"}
        model["content"].cells[-1].outputs = [{"output_type": "stream", "name": "stdout", "text": "ran\n"}]
        await manager.save(model, name)

    for p in NOTEBOOKS:
        asyncio.run(open_run_save(p.name))
        assert (tmp_path / "notebooks" / p.name).read_text() == p.read_text(), p.name
    assert {p.name for p in (tmp_path / "notebooks").iterdir()} == before


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_name_their_kernel_and_never_write_figures_directly(path):
    nb = jupytext.read(path)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", "JupyterLab would ask for a kernel"
    text = path.read_text()
    assert "paths.FIGURES" not in text and "figure_dir(smoke, publish)" in text


EXECUTED = NOTEBOOKS[0].parent / "executed"


def cells_of(nb):
    """(kind, source) of each cell; papermill's injected parameters are the run's, not the source's."""
    return [(c.cell_type, "".join(c.source).strip()) for c in nb.cells
            if "injected-parameters" not in c.get("metadata", {}).get("tags", [])]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_executed_notebook_is_of_its_source(path):
    """notebooks/executed/ holds each notebook as `make figures` ran it; one whose cells differ
    from its .py is older than its source: run `make figures` again."""
    import nbformat
    executed = EXECUTED / f"{path.stem}.ipynb"
    assert executed.exists(), f"{executed} is missing: make figures writes it"
    ran = nbformat.read(executed, as_version=4)
    assert cells_of(ran) == cells_of(jupytext.read(path)), f"{executed.name} is older than {path.name}: make figures"
    assert "widgets" not in ran.metadata and executed.stat().st_size < 3_000_000
    assert ran.metadata.get("papermill", {}).get("parameters", {}).get("publish") is True, "not a full-settings run"


def test_publishing_drops_the_parameters_cell_and_this_machines_paths(tmp_path):
    import json
    import sys
    sys.path.insert(0, str(NOTEBOOKS[0].parent))
    from publish import ROOT, publish
    nb = {"cells": [{"cell_type": "code", "metadata": {"tags": ["injected-parameters"]}, "source": "publish = True",
                     "outputs": [], "execution_count": 1},
                    {"cell_type": "code", "metadata": {}, "source": "print(paths.DATA)", "execution_count": 2,
                     "outputs": [{"output_type": "stream", "name": "stdout", "text": [f"read {ROOT}/data/rplan\n"]},
                                 {"output_type": "display_data", "metadata": {},
                                  "data": {"text/markdown": f"| a | {Path.home()}/x |", "text/plain": "t"}}]}],
          "metadata": {"papermill": {"parameters": {"publish": True}}}, "nbformat": 4, "nbformat_minor": 5}
    src = tmp_path / "in" / "05_x.ipynb"
    src.parent.mkdir()
    src.write_text(json.dumps(nb))
    out = json.loads(publish(src, tmp_path / "out").read_text())
    assert [c["source"] for c in out["cells"]] == ["print(paths.DATA)"]
    assert out["cells"][0]["outputs"][0]["text"] == ["read data/rplan\n"]
    assert out["cells"][0]["outputs"][1]["data"]["text/markdown"] == "| a | ~/x |"
    assert out["metadata"]["papermill"]["parameters"] == {"publish": True}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_the_executed_notebooks_show_no_machines_paths(path):
    import json
    nb = json.loads((EXECUTED / f"{path.stem}.ipynb").read_text())
    texts = ["".join(o.get("text", "")) + "".join("".join(v) for k, v in o.get("data", {}).items() if k.startswith("text/"))
             for c in nb["cells"] for o in c.get("outputs", [])]
    absolute = [m.group(0) for t in texts for m in re.finditer(r"(/[\w.-]+)+/(data/rplan|ergoshort|build|notebooks)\b", t)]
    assert not absolute, f"{path.stem}: {absolute[:3]}: publish it again (python notebooks/publish.py)"
    assert not any("injected-parameters" in c.get("metadata", {}).get("tags", []) for c in nb["cells"])
