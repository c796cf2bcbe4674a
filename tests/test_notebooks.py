"""Notebook hygiene: a `parameters` cell with `smoke: bool = False` and a comment per knob, and
the py:percent source survives a round trip through .ipynb (jupytext pairing leaves no diff)."""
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
    cfg = load_jupytext_config(str(path))        # the project's filters (pyproject.toml)
    text = path.read_text()
    nb = jupytext.reads(text, fmt="py:percent")
    ipynb = jupytext.writes(nb, fmt="ipynb")
    back = jupytext.writes(jupytext.reads(ipynb, fmt="ipynb"), fmt="py:percent", config=cfg)
    assert back == text


def test_jupytext_sync_with_the_project_config_leaves_the_py_unchanged(tmp_path):
    import shutil
    import subprocess
    import sys
    root = Path(__file__).parent.parent
    shutil.copy(root / "pyproject.toml", tmp_path / "pyproject.toml")
    (tmp_path / "notebooks").mkdir()
    for p in NOTEBOOKS:
        shutil.copy(p, tmp_path / "notebooks" / p.name)
    files = [str(tmp_path / "notebooks" / p.name) for p in NOTEBOOKS]
    jt = [sys.executable, "-m", "jupytext"]
    subprocess.run(jt + ["--sync"] + files, check=True, capture_output=True)
    for p in NOTEBOOKS:
        assert (tmp_path / "notebooks" / (p.stem + ".ipynb")).exists()
    # touch the notebooks (as saving in Jupyter does) and sync again: the .py must not change
    for f in files:
        ipynb = Path(f).with_suffix(".ipynb")
        ipynb.write_text(ipynb.read_text())
    subprocess.run(jt + ["--sync"] + [str(Path(f).with_suffix(".ipynb")) for f in files], check=True, capture_output=True)
    for p in NOTEBOOKS:
        assert (tmp_path / "notebooks" / p.name).read_text() == p.read_text(), p.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebooks_name_their_kernel_and_never_write_figures_directly(path):
    nb = jupytext.read(path)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3", "JupyterLab would ask for a kernel"
    text = path.read_text()
    assert "paths.FIGURES" not in text and "figure_dir(smoke, publish)" in text
