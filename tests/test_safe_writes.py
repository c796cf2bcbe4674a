"""No write follows a link out of the output folder: links planted under every temp and output
name of the writers are replaced or refused, their targets never touched."""
import os
import subprocess
import sys

import pytest

from ergoshort.io.export import FORMATS, SUFFIX, export_plans, file_stems
from ergoshort.core.plan import write_jsonl
from ergoshort.core.safefile import LinkError, atomic_write, copy_regular, open_append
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


def test_a_failed_write_names_the_file_and_leaves_no_temp(tmp_path):
    """A full disk mid-write (simulated: the data source fails with ENOSPC, as `write` does), and
    a library writer failing in its own words (ifcopenshell says "An unknown error occurred"):
    the error names the target, not a temp file, and the folder holds only what was there."""
    import errno

    from ergoshort.core.safefile import write_via
    (tmp_path / "keep.txt").write_text("mine")

    def full_disk():
        yield "a line\n"
        raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(OSError) as e:
        atomic_write(tmp_path / "plans.jsonl", full_disk())
    assert e.value.filename == str(tmp_path / "plans.jsonl") and e.value.errno == errno.ENOSPC

    def library_writer(path):
        path.write_bytes(b"")                   # what it leaves: a 0-byte file
        raise RuntimeError("An unknown error occurred")
    with pytest.raises(OSError, match="is the disk full") as e:
        write_via(tmp_path / "plan.ifc", library_writer)
    assert e.value.filename == str(tmp_path / "plan.ifc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.txt"]


def test_a_name_too_long_for_the_file_system_is_refused_before_the_model_runs(tmp_path, capsys, monkeypatch):
    """`design` names its outputs after the drawing: a 249-character name makes a 259-byte
    `-fit.json`; refused, naming the limit, before any plan is decoded and with nothing written."""
    from ergoshort.apps import design as design_module
    from ergoshort.apps.cli import main
    from ergoshort.apps.demo import demo_prompts
    flat = demo_prompts()[0].replace(id="x" * 249)          # flat-sized: smaller outlines are refused first
    src = export_plans([flat], tmp_path / "src", "svg")[0]
    monkeypatch.setattr(design_module, "design", lambda *a, **k: pytest.fail("decoded before refusing"))
    assert main(["design", str(src), "--out", str(tmp_path / "o")]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error")]
    assert len(err) == 1 and "bytes; file systems allow 255" in err[0] and not (tmp_path / "o").exists()


def test_an_output_file_option_never_takes_a_folder(tmp_path, capsys):
    from ergoshort.apps.cli import main
    prompts = write_jsonl(tmp_path / "p.jsonl", [l_shaped_plan("a")])
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "f").write_text("mine")
    assert main(["generate", "ce", "--prompts", str(prompts), "--out", str(tmp_path / "d"), "--force"]) == 2
    assert "is a folder; the output is a file" in capsys.readouterr().err
    assert (tmp_path / "d" / "f").read_text() == "mine"
