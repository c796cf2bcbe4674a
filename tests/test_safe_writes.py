"""No write follows a link out of the output folder: links planted under every temp and output
name of the writers are replaced or refused, their targets never touched."""
import os
import subprocess
import sys

import pytest

from ergoshort.export import FORMATS, SUFFIX, export_plans, file_stems
from ergoshort.plan import write_jsonl
from ergoshort.safefile import LinkError, atomic_write, copy_regular, open_append
from synthetic import l_shaped_plan


def victim(tmp_path, name="victim.txt"):
    v = tmp_path / "elsewhere" / name
    v.parent.mkdir(exist_ok=True)
    v.write_text("keep me")
    return v


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_replaces_links_at_its_temp_and_output_names_and_never_writes_through_them(tmp_path, fmt):
    if fmt in ("dxf", "ifc"):
        pytest.importorskip("ezdxf" if fmt == "dxf" else "ifcopenshell")
    plan = l_shaped_plan("flat")
    out = tmp_path / "out"
    out.mkdir()
    name = file_stems([plan])[0] + SUFFIX[fmt]
    a, b = victim(tmp_path, "a.txt"), victim(tmp_path, "b.txt")
    (out / f".{name}.tmp").symlink_to(a)          # the temp name the writers once used
    (out / name).symlink_to(b)                    # and the output itself
    export_plans([plan], out, fmt, force=True)
    assert a.read_text() == "keep me" and b.read_text() == "keep me"
    assert (out / name).is_file() and not (out / name).is_symlink()
    assert [p.name for p in out.iterdir() if p.name.startswith(f".{name}.") and not p.is_symlink()] == []


def test_an_atomic_write_onto_a_dangling_link_makes_a_file_and_nothing_elsewhere(tmp_path):
    target = tmp_path / "elsewhere" / "new.txt"
    target.parent.mkdir()
    link = tmp_path / "out.json"
    link.symlink_to(target)
    atomic_write(link, ["{}\n"])
    assert not target.exists() and link.is_file() and not link.is_symlink()


def test_appending_and_copying_refuse_links(tmp_path):
    v = victim(tmp_path)
    link = tmp_path / "gen.jsonl"
    link.symlink_to(v)
    with pytest.raises(LinkError, match="symbolic link"):
        open_append(link)
    dangling = tmp_path / "d.jsonl"
    dangling.symlink_to(tmp_path / "elsewhere" / "nothing.jsonl")
    with pytest.raises(LinkError):
        open_append(dangling)
    assert not (tmp_path / "elsewhere" / "nothing.jsonl").exists()
    with pytest.raises(LinkError, match="not copying"):
        copy_regular(link, tmp_path / "copy.jsonl")
    assert v.read_text() == "keep me" and not (tmp_path / "copy.jsonl").exists()
    with open_append(tmp_path / "plain.jsonl") as f:       # a plain path is fine
        f.write("x\n")
    copy_regular(tmp_path / "plain.jsonl", tmp_path / "copy.jsonl")
    assert (tmp_path / "copy.jsonl").read_text() == "x\n"


def test_generate_refuses_an_output_that_is_a_link_in_one_line(tmp_path):
    pytest.importorskip("transformers")
    prompts = write_jsonl(tmp_path / "p.jsonl", [l_shaped_plan("flat")])
    v = victim(tmp_path)
    out = tmp_path / "gen.jsonl"
    out.symlink_to(v)
    cmd = [sys.executable, "-m", "ergoshort", "generate", "ce", "--prompts", str(prompts), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "symbolic link" in r.stderr, r.stderr
    assert v.read_text() == "keep me"
    r = subprocess.run(cmd + ["--force"], capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert r.returncode == 0, r.stderr
    assert v.read_text() == "keep me" and out.is_file() and not out.is_symlink()
