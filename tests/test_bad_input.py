"""A careless or hostile user: every case ends in one line `error: ...` naming the item, exit 2,
no traceback, and the files that must survive unchanged."""
import hashlib
import json
import random
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from data_prep.__main__ import main as data_prep_main
from ergoshort.core import paths
from ergoshort.apps.cli import main as ergoshort_main
from ergoshort.generation.generate import generate, prompt_problem, written_ids
from ergoshort.training.model import CheckpointError, load_model, save_model
from ergoshort.core.plan import FloorPlan, FrontDoor, PlanError, canonical_polygon, write_jsonl
from synthetic import guillotine_plan, l_shaped_plan


def run(main, args, capsys):
    """(exit code, stderr) of a CLI called in-process (the same path as the console)."""
    try:
        rc = main(args)
    except SystemExit as e:        # argparse
        rc = e.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


def fails(main, args, capsys, *names):
    rc, err = run(main, args, capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith("error: ")]
    assert rc == 2 and len(lines) == 1, err
    for n in names:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


def digest(*files):
    h = hashlib.sha256()
    for f in files:
        for p in sorted(Path(f).rglob("*")) if Path(f).is_dir() else [Path(f)]:
            if p.is_file():
                h.update(p.name.encode() + p.read_bytes())
    return h.hexdigest()


@pytest.fixture()
def prompts(tmp_path):
    rng = random.Random(3)
    return write_jsonl(tmp_path / "prompts.jsonl", [guillotine_plan(rng, 4, f"p{i}") for i in range(6)])


# --- data loss ---------------------------------------------------------------------------

def test_export_takes_a_plain_name_and_never_replaces_a_shipped_model(capsys):
    before = digest(paths.PRETRAINED / "ce")
    for name in ("../..", "/tmp/x", "a/b", ".."):
        fails(ergoshort_main, ["export", "ergo", name], capsys, name)
    fails(ergoshort_main, ["export", "ergo", "ce"], capsys, "ce", "--force")
    assert digest(paths.PRETRAINED / "ce") == before


def test_export_needs_a_model_folder(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    fails(ergoshort_main, ["export", str(tmp_path), "x"], capsys, tmp_path, "not a model folder")
    assert (tmp_path / "notes.txt").read_text() == "mine" and not (paths.PRETRAINED / "x").exists()


def test_generate_refuses_to_overwrite_its_prompts_or_an_existing_output(prompts, tmp_path, capsys):
    before = digest(prompts)
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(prompts), "--out", str(prompts)], capsys,
          prompts, "also an input")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(prompts), "--out", str(prompts), "--force"], capsys,
          "also an input")
    assert digest(prompts) == before
    out = tmp_path / "gen.jsonl"
    out.write_text('{"id": "mine"}\n')
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(prompts), "--out", str(out)], capsys, out, "--force")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(prompts), "--out", str(out), "--limit", "0"], capsys,
          "--limit")
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(empty), "--out", str(out), "--force"], capsys,
          empty, "no prompts")
    assert out.read_text() == '{"id": "mine"}\n'


def test_data_prep_refuses_an_existing_output_and_an_empty_source(tmp_path, capsys):
    src = tmp_path / "src.zip"
    with zipfile.ZipFile(src, "w") as z:
        z.writestr("readme.txt", "no plans here")
    out = tmp_path / "prepared"
    out.mkdir()
    (out / "train.jsonl").write_text("old\n")
    fails(data_prep_main, ["rplan", "--source", str(src), "--out", str(out)], capsys, out, "--force")
    assert (out / "train.jsonl").read_text() == "old\n"
    fails(data_prep_main, ["rplan", "--source", str(src), "--out", str(tmp_path / "new")], capsys, src, "no plans")
    for bad in (["--limit", "0"], ["--limit", "-3"], ["--workers", "0"]):
        fails(data_prep_main, ["rplan", "--source", str(src), "--out", str(tmp_path / "n2"), *bad], capsys, bad[0])
    notzip = tmp_path / "fake.zip"
    notzip.write_text("hello")
    fails(data_prep_main, ["rplan", "--source", str(notzip), "--out", str(tmp_path / "n3")], capsys, notzip, "zip")


def test_data_prep_check_on_empty_splits_and_on_a_missing_folder(tmp_path, capsys):
    for s in ("train", "valid", "test"):
        (tmp_path / f"{s}.jsonl").write_text("")
    rc, _ = run(data_prep_main, ["check", str(tmp_path)], capsys)
    assert rc == 0
    fails(data_prep_main, ["check", str(tmp_path / "nope")], capsys, "nope")


def test_data_prep_swaps_its_files_in_whole_or_not_at_all(tmp_path, capsys):
    """A folder where a split should be stops the swap before any file is replaced; a split
    replaced by another run's is found by `check` from the manifest's digests."""
    from data_prep.pipeline import _digest, swap_in
    from data_prep.readers import SourceError
    rng = random.Random(1)
    lines = lambda tag: [json.dumps(guillotine_plan(rng, 4, f"{tag}{i}").to_dict()) + "\n" for i in range(3)]  # noqa: E731
    first = {f"{s}.jsonl": lines(s) for s in ("train", "valid", "test")}
    first["dropped.jsonl"] = []
    first["manifest.json"] = [json.dumps({"sha256": {k: _digest(v) for k, v in first.items()}}) + "\n"]
    out = tmp_path / "prepared"
    swap_in(out, first)
    rc, _ = run(data_prep_main, ["check", str(out)], capsys)
    assert rc == 0
    before = (out / "train.jsonl").read_bytes()
    (out / "valid.jsonl").unlink()
    (out / "valid.jsonl").mkdir()
    second = {**first, "train.jsonl": lines("new")}
    with pytest.raises(SourceError, match="valid.jsonl: is not a file"):
        swap_in(out, second)
    assert (out / "train.jsonl").read_bytes() == before and sorted(p.name for p in out.iterdir()) == sorted(first)
    (out / "valid.jsonl").rmdir()
    write_jsonl(out / "valid.jsonl", [guillotine_plan(rng, 4, "v")])
    write_jsonl(out / "train.jsonl", [guillotine_plan(rng, 4, "t")])      # another run's train split
    fails(data_prep_main, ["check", str(out)], capsys, "train.jsonl, valid.jsonl", "mixed")


def test_data_prep_force_stops_before_converting_when_a_split_is_a_folder(rplan_zip, tmp_path, capsys):
    out = tmp_path / "prepared"
    out.mkdir()
    (out / "train.jsonl").write_text("old\n")
    (out / "valid.jsonl").mkdir()
    fails(data_prep_main, ["rplan", "--source", str(rplan_zip), "--out", str(out), "--limit", "5", "--force"],
          capsys, "valid.jsonl", "not a file")
    assert (out / "train.jsonl").read_text() == "old\n"


def _png(path, mode):
    from PIL import Image
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new(mode, (8, 8)).save(path)


def test_a_mixed_folder_is_refused_and_repeated_stems_get_distinct_ids(tmp_path):
    from data_prep.readers import SourceError, open_source
    _png(tmp_path / "mixed" / "1.png", "RGBA")
    _png(tmp_path / "mixed" / "2.png", "RGB")
    with pytest.raises(SourceError, match="mixes raw"):
        open_source(tmp_path / "mixed")
    _png(tmp_path / "same" / "a" / "7.png", "RGB")
    _png(tmp_path / "same" / "b" / "7.png", "RGB")
    _png(tmp_path / "same" / "b" / "8.png", "RGB")
    src = open_source(tmp_path / "same")
    ids = sorted(src.plan_id(i) for i in src.items())
    assert ids == ["8", "a/7", "b/7"]


def test_evaluate_keeps_files_with_the_same_name_apart_and_refuses_to_overwrite_json(tmp_path, capsys):
    for d, n in (("a", 1), ("b", 2)):
        (tmp_path / d).mkdir()
        write_jsonl(tmp_path / d / "gen.jsonl", [l_shaped_plan(f"x{i}") for i in range(n)])
    rc, _ = run(ergoshort_main, ["evaluate", str(tmp_path / "a/gen.jsonl"), str(tmp_path / "b/gen.jsonl"),
                                 "--json", str(tmp_path / "m.json")], capsys)
    tables = json.loads((tmp_path / "m.json").read_text())
    assert rc == 0 and sorted(tables) == ["a/gen", "b/gen"]
    assert tables["a/gen"]["plans"] == 1 and tables["b/gen"]["plans"] == 2
    fails(ergoshort_main, ["evaluate", str(tmp_path / "a/gen.jsonl"), "--json", str(tmp_path / "m.json")], capsys,
          "m.json", "--force")
    fails(ergoshort_main, ["evaluate", str(tmp_path / "a/gen.jsonl"), "--json", str(tmp_path / "a/gen.jsonl"),
                           "--force"], capsys, "also an input")


# --- training --------------------------------------------------------------------------

def test_a_complete_checkpoint_tmp_is_recovered(smoke_data, tmp_path):
    from ergoshort.training.train import make_config, train
    run_dir = tmp_path / "run"
    cfg = make_config("smoke", {"max_steps": "6"}, data=str(smoke_data), out=str(run_dir))
    train(cfg, progress=False)
    (run_dir / "checkpoint").rename(run_dir / "checkpoint.tmp")     # killed between rmtree and rename
    train(make_config("smoke", {"max_steps": "8"}, data=str(smoke_data), out=str(run_dir)), progress=False)
    steps = [json.loads(line).get("step") for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    losses = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert not (run_dir / "checkpoint.tmp").exists()
    assert [r["step"] for r in losses if "loss" in r] == [4, 6, 8]   # resumed at 6, not restarted at 0
    assert max(s for s in steps if s) == 8


def test_a_bad_setting_writes_nothing_and_the_corrected_rerun_works(smoke_data, tmp_path, capsys):
    out = tmp_path / "run"
    base = ["train", "--preset", "smoke", "--data", str(smoke_data), "--out", str(out)]
    fails(ergoshort_main, base + ["--set", "model.n_head=3"], capsys, "model.n_head")
    fails(ergoshort_main, base + ["--set", "lr=abc"], capsys, "lr", "abc")
    fails(ergoshort_main, base + ["--set", "objective=mse"], capsys, "objective")
    fails(ergoshort_main, base + ["--set", "nolr"], capsys, "nolr")
    fails(ergoshort_main, base + ["--set", "model.n_embd=65536", "model.n_head=1"], capsys, "million parameters")
    assert not out.exists()
    rc, _ = run(ergoshort_main, base + ["--set", "max_steps=4"], capsys)
    assert rc == 0 and (out / "checkpoint" / "COMPLETE").exists()
    (out / "config.json").write_text("{broken")
    fails(ergoshort_main, base + ["--set", "max_steps=4"], capsys, out / "config.json", "JSON")


# --- models ----------------------------------------------------------------------------

def test_strict_loading(tmp_path, capsys):
    d = save_model(load_model("ce"), tmp_path / "m")
    cfg = json.loads((d / "config.json").read_text())
    for change, words in (({"n_layer": cfg["n_layer"] + 2}, "missing"), ({"n_layer": cfg["n_layer"] - 1}, "unexpected"),
                          ({"n_embd": cfg["n_embd"] // 2}, "shapes")):
        (d / "config.json").write_text(json.dumps({**cfg, **change}))
        with pytest.raises(CheckpointError, match=words):
            load_model(d)
        fails(ergoshort_main, ["generate", str(d), "--out", str(tmp_path / "g.jsonl")], capsys, d, words)
    (d / "config.json").write_text("{not json")
    fails(ergoshort_main, ["generate", str(d), "--out", str(tmp_path / "g.jsonl")], capsys, "config.json")
    assert not (tmp_path / "g.jsonl").exists()


def test_a_config_no_plan_model_can_have_is_refused_before_any_weight_is_allocated(tmp_path, monkeypatch):
    d = save_model(load_model("ce"), tmp_path / "m")
    cfg = json.loads((d / "config.json").read_text())
    import ergoshort.training.model as m
    monkeypatch.setattr(m.PlanGPT, "from_pretrained", lambda *a, **k: pytest.fail("weights were allocated"))
    for change, words in (({"vocab_size": 100}, "vocab_size is 100"), ({"n_xy": 1}, "n_xy 1"),
                          ({"n_layer": 4000}, "n_layer 4000"), ({"n_embd": 65536, "n_head": 1}, "million parameters"),
                          ({"n_head": 5}, "multiple of n_head"), ({"n_layer": "4"}, "whole number")):
        (d / "config.json").write_text(json.dumps({**cfg, **change}))
        with pytest.raises(CheckpointError, match=words):
            load_model(d)


# --- arguments and inputs ----------------------------------------------------------------

@pytest.mark.parametrize("args,names", [
    (["generate", "ce", "--out", "{o}", "--batch-size", "0"], ["--batch-size"]),
    (["generate", "ce", "--out", "{o}", "--n", "-1"], ["--n"]),
    (["generate", "ce", "--out", "{o}", "--temperature", "-1"], ["--temperature"]),
    (["generate", "ce", "--out", "{o}", "--top-p", "1.5"], ["--top-p"]),
    (["generate", "ce", "--out", "{o}", "--device", "bogus"], ["bogus"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{t}/missing.jsonl"], ["missing.jsonl"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{t}"], ["is a folder"]),
    (["generate", "nosuchmodel", "--out", "{o}"], ["nosuchmodel"]),
    (["draw", "{t}/missing.jsonl"], ["missing.jsonl"]),
    (["draw", "{p}", "--cols", "0", "--out", "{t}/d.png"], ["--cols"]),
    (["evaluate", "{t}"], ["is a folder"]),
    (["export-plan", "{p}", "--format", "svg", "--out", "{t}/svg", "--scale-m", "-1"], ["--scale-m"]),
    (["room-sizes", "--data", "{t}/none"], ["train.jsonl"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--decoding", "constrained", "--programme", "sauna=1"],
     ["sauna"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--programme", "bathroom=1"], ["--programme", "constrained"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--reserve"], ["--reserve", "constrained"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--keep-always"], ["--keep-always", "constrained"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--required-first"], ["--required-first", "constrained"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--backtrack", "3"], ["--backtrack", "constrained"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--decoding", "constrained", "--backtrack", "-1"],
     ["--backtrack", "-1"]),
    (["complete", "{p}", "--keep", "sofa", "--out", "{o}"], ["sofa"]),
    (["complete", "{p}", "--keep", "9", "--out", "{o}"], ["--keep 9", "rooms"]),
    (["complete", "{p}", "--keep", "0", "--out", "{p}"], ["also an input"]),
])
def test_arguments_are_checked(args, names, prompts, tmp_path, capsys):
    fill = {"o": str(tmp_path / "out.jsonl"), "t": str(tmp_path), "p": str(prompts)}
    fails(ergoshort_main, [a.format(**fill) for a in args], capsys, *names)
    assert not (tmp_path / "out.jsonl").exists()


BAD_LINES = {
    "rooms_null": '{"id": "a", "boundary": [[0,0],[9,0],[9,9],[0,9]], "door": [[0,0],[3,0]], "rooms": null}',
    "bad_bytes": b'{"id": "\xff\xfe"}',
    "deep": "[" * 100000 + "]" * 100000,
    "not_json": "{oops",
    "door_short": '{"id": "b", "boundary": [[0,0],[9,0],[9,9]], "door": [[0,0]]}',
}


@pytest.mark.parametrize("case", sorted(BAD_LINES))
def test_malformed_prompt_lines_are_named(case, tmp_path, capsys):
    f = tmp_path / "p.jsonl"
    line = BAD_LINES[case]
    f.write_bytes((line if isinstance(line, bytes) else line.encode()) + b"\n")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(f), "--out", str(tmp_path / "g.jsonl")], capsys,
          f"{f}:1")
    assert not (tmp_path / "g.jsonl").exists()
    rc, err = run(ergoshort_main, ["evaluate", str(f)], capsys)     # evaluate counts them as unparsable
    assert rc == 0 and f"{f}:1" in err


def test_bad_prompts_become_error_records_and_the_run_goes_on(tmp_path):
    good = l_shaped_plan("good")
    # a crenellated top edge: 300 boundary vertices, more than the 320-token context can hold
    top = [p for x in range(0, 150) for p in ((x, 10 + 3 * (x % 2)), (x + 1, 10 + 3 * (x % 2)))]
    stairs = canonical_polygon(top + [(150, 200), (0, 200)])
    too_long = FloorPlan(stairs, FrontDoor((0, 100), (0, 110)), (), "long")
    off_door = good.replace(id="door", door=FrontDoor((60, 60), (70, 60)))
    assert prompt_problem(good) is None
    assert prompt_problem(too_long).startswith("prompt_too_long")
    assert prompt_problem(off_door).startswith("door_not_on_boundary")
    recs = generate(load_model("ce"), [too_long, good, off_door], batch_size=2, progress=False)
    assert [r.id for r in recs] == ["long", "good", "door"]
    assert recs[0].code == "prompt_too_long" and recs[2].code == "door_not_on_boundary"
    assert recs[1].plan is not None or not recs[1].code.startswith(("prompt", "door"))


# --- lost work -------------------------------------------------------------------------

def test_sigint_leaves_valid_jsonl_and_resume_completes_it(tmp_path):
    rng = random.Random(5)
    prompts = write_jsonl(tmp_path / "p.jsonl", [guillotine_plan(rng, 5, f"q{i}") for i in range(24)])
    out, ref = tmp_path / "g.jsonl", tmp_path / "ref.jsonl"
    cmd = [sys.executable, "-m", "ergoshort", "generate", "ce", "--prompts", str(prompts), "--batch-size", "4",
           "--decoding", "sample", "--seed", "3"]
    # as from a terminal: a run started in the background by a script inherits SIGINT ignored
    proc = subprocess.Popen(cmd + ["--out", str(out)], stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and (not out.exists() or out.read_text().count("\n") < 8):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130 and "Traceback" not in err and "--resume" in err
    header, *lines = out.read_text().splitlines()
    assert "ergoshort_settings" in json.loads(header)
    assert 8 <= len(lines) < 24 and len(lines) % 4 == 0                 # whole batches only
    assert all(json.loads(line)["id"].startswith("q") for line in lines)  # every line valid JSON
    with open(out, "a") as f:
        f.write('{"id": "q99", "rooms"')                                 # a line cut short by a kill
    r = subprocess.run(cmd + ["--out", str(out), "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    subprocess.run(cmd + ["--out", str(ref)], capture_output=True, check=True)
    assert sorted(out.read_text().splitlines()) == sorted(ref.read_text().splitlines())
    assert written_ids(out) == {f"q{i}" for i in range(24)}


# --- fuzz --------------------------------------------------------------------------------

json_values = st.recursive(st.none() | st.booleans() | st.integers(-300, 300) | st.floats(allow_nan=False) |
                           st.text(max_size=5),
                           lambda inner: st.lists(inner, max_size=5) | st.dictionaries(
                               st.sampled_from(["id", "boundary", "door", "rooms", "type", "polygon", "error", "x"]),
                               inner, max_size=5), max_leaves=30)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(values=st.lists(json_values, min_size=1, max_size=4))
def test_fuzzed_lines_give_only_clean_errors(values, tmp_path_factory):
    from ergoshort.evaluation.metrics import evaluate, load_for_evaluation
    from ergoshort.core.plan import read_jsonl
    f = tmp_path_factory.mktemp("fz") / "f.jsonl"
    f.write_text("".join(json.dumps(v) + "\n" for v in values))
    problems: list[str] = []
    evaluate(load_for_evaluation(f, problems))                 # never raises: bad lines count as unparsable
    try:
        plans = read_jsonl(f)                                  # the prompt reader of generate
    except PlanError as e:
        assert str(f) in str(e)
    else:
        for p in plans:
            prompt_problem(p)                                  # a code or None, never an exception


def test_fuzzed_prompts_through_the_cli(tmp_path, capsys):
    rng = random.Random(11)
    for k in range(6):
        f = tmp_path / f"f{k}.jsonl"
        plan = l_shaped_plan(f"z{k}").to_dict()
        key = rng.choice(["boundary", "door", "rooms", "id"])
        plan[key] = rng.choice([None, 3, "x", [[1]], [[1, 2, 3]], {"a": 1}, [[-5, 9999]], [[0.5, 1]]])
        f.write_text(json.dumps(plan) + "\n")
        rc, err = run(ergoshort_main, ["generate", "ce", "--prompts", str(f), "--out", str(tmp_path / f"g{k}.jsonl")],
                      capsys)
        assert rc in (0, 2)
        if rc == 2:
            assert err.count("error: ") == 1 and str(f) in err


# --- the third round: outputs that are not regular files ---------------------------------

def _node(path: Path, kind: str) -> Path:
    """A FIFO, or a character device like /dev/null (needs root, as these machines run)."""
    import os
    import stat
    if kind == "fifo":
        os.mkfifo(path)
    else:
        if os.geteuid() != 0:
            pytest.skip("making a device node needs root")
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    return path


def _still(path: Path, kind: str) -> bool:
    import os
    import stat
    mode = os.stat(path).st_mode
    return stat.S_ISFIFO(mode) if kind == "fifo" else stat.S_ISCHR(mode)


@pytest.fixture()
def splits(tmp_path):
    rng = random.Random(4)
    d = tmp_path / "data"
    d.mkdir()
    for split, n in (("train", 12), ("valid", 4), ("test", 4)):
        write_jsonl(d / f"{split}.jsonl", [guillotine_plan(rng, 4, f"{split}{i}") for i in range(n)])
    return d


def test_room_sizes_are_not_learned_from_a_handful_of_plans_without_force(splits, tmp_path, capsys):
    out = tmp_path / "sizes.json"
    fails(ergoshort_main, ["room-sizes", "--data", str(splits), "--out", str(out)], capsys, "12 plans", "--force")
    assert not out.exists()
    rc, _ = run(ergoshort_main, ["room-sizes", "--data", str(splits), "--out", str(out), "--force"], capsys)
    assert rc == 0 and json.loads(out.read_text())["min_area"]


def test_reproduce_refuses_an_empty_split_before_training(splits, tmp_path, capsys):
    (splits / "test.jsonl").write_text("")
    fails(ergoshort_main, ["reproduce", "--preset", "smoke", "--budget-minutes", "1", "--data", str(splits),
                           "--out", str(tmp_path / "res")], capsys, "test.jsonl", "holds no plans")
    assert not (tmp_path / "res").exists()


def test_bad_fid_weights_are_refused_before_the_realism_work(prompts, tmp_path, capsys, monkeypatch):
    from ergoshort.evaluation import realism
    monkeypatch.setattr(realism, "realism", lambda *a, **k: pytest.fail("realism ran before the weights were read"))
    bad = tmp_path / "net.pt"
    bad.write_bytes(b"not torchscript")
    fails(ergoshort_main, ["evaluate", str(prompts), "--realism", "--prompts", str(prompts), "--fid-weights", str(bad)],
          capsys, bad, "TorchScript")


# every command's output option: (command line with {out}, the node's name)
OUTPUTS = [
    (["evaluate", "{p}", "--json", "{out}"], "m.json"),
    (["draw", "{p}", "--out", "{out}"], "f.png"),
    (["demo", "--out", "{out}"], "d.png"),
    (["generate", "ce", "--prompts", "{p}", "--out", "{out}"], "g.jsonl"),
    (["complete", "{p}", "--keep", "0", "--out", "{out}"], "c.jsonl"),
    (["room-sizes", "--data", "{d}", "--out", "{out}"], "s.json"),
    (["plausible", "--data", "{d}", "--out", "{out}"], "q.json"),
    (["export-plan", "{p}", "--format", "svg", "--out", "{out}"], "svg"),
    (["explain", "{p}", "--out", "{out}"], "ex"),
    (["train", "--preset", "smoke", "--data", "{d}", "--out", "{out}"], "run"),
    (["reproduce", "--preset", "smoke", "--budget-minutes", "1", "--data", "{d}", "--out", "{out}"], "res"),
]


@pytest.mark.parametrize("kind", ["fifo", "device"])
@pytest.mark.parametrize("args,name", OUTPUTS, ids=[a[0] for a, _ in OUTPUTS])
def test_no_output_option_replaces_a_device_or_a_fifo(args, name, kind, prompts, splits, tmp_path, capsys):
    node = _node(tmp_path / name, kind)
    fill = {"p": str(prompts), "d": str(splits), "out": str(node)}
    fails(ergoshort_main, [a.format(**fill) for a in args], capsys, node)
    assert _still(node, kind)


@pytest.mark.parametrize("force", [False, True])
@pytest.mark.parametrize("args,name", OUTPUTS, ids=[a[0] for a, _ in OUTPUTS])
def test_no_command_writes_through_a_link_at_its_output(args, name, force, prompts, splits, tmp_path, capsys):
    """A link planted at the output's name, to a file or a folder outside: the victim is never
    written (refused, or with --force the link itself replaced)."""
    victim = tmp_path / "elsewhere"
    victim.mkdir()
    target = victim / "victim"
    if "." in name:
        target.write_text("victim's own")
    else:
        target.mkdir()
    link = tmp_path / name
    link.symlink_to(target)
    fill = {"p": str(prompts), "d": str(splits), "out": str(link)}
    run(ergoshort_main, [a.format(**fill) for a in args] + (["--force"] if force else []), capsys)
    assert sorted(p.name for p in victim.iterdir()) == ["victim"]
    if target.is_file():
        assert target.read_text() == "victim's own"
    else:
        assert not any(target.iterdir()), name


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_data_prep_refuses_a_device_or_a_fifo_as_its_folder(kind, tmp_path, capsys):
    node = _node(tmp_path / "out", kind)
    fails(data_prep_main, ["rplan", "--source", str(tmp_path), "--out", str(node)], capsys, node)
    assert _still(node, kind)


def test_force_writes_into_a_device_without_replacing_it(prompts, tmp_path, capsys):
    node = _node(tmp_path / "null", "device")
    rc, _ = run(ergoshort_main, ["evaluate", str(prompts), "--json", str(node), "--force"], capsys)
    assert rc == 0 and _still(node, "device")


def test_evaluate_json_to_standard_output(prompts, capsys):
    assert ergoshort_main(["evaluate", str(prompts), "--json", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["plans"] == 6


@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_outputs_keep_the_umask_mode(umask, mode, prompts, tmp_path, capsys):
    import os
    old = os.umask(umask)
    try:
        assert ergoshort_main(["evaluate", str(prompts), "--json", str(tmp_path / "m.json")]) == 0
        assert ergoshort_main(["draw", str(prompts), "--out", str(tmp_path / "f.png")]) == 0
    finally:
        os.umask(old)
    for f in ("m.json", "f.png"):
        assert (tmp_path / f).stat().st_mode & 0o777 == mode, f


# --- inputs that never end ---------------------------------------------------------------

def test_special_files_and_endless_lines_are_refused_as_input(tmp_path, capsys, monkeypatch):
    import os
    import stat

    from ergoshort.core import plan as plan_module
    fifo = _node(tmp_path / "p.jsonl", "fifo")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(fifo), "--out", str(tmp_path / "g.jsonl")], capsys,
          fifo, "FIFO")
    if os.geteuid() == 0:
        zero = tmp_path / "zero"
        os.mknod(zero, 0o666 | stat.S_IFCHR, os.makedev(1, 5))       # like /dev/zero
        fails(ergoshort_main, ["evaluate", str(zero)], capsys, zero, "device")
    monkeypatch.setattr(plan_module, "MAX_LINE_BYTES", 1000)
    long = tmp_path / "long.jsonl"
    long.write_text('{"id": "a", "boundary": [' + "[0, 0]," * 500)     # no newline, as /dev/zero gives none
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(long), "--out", str(tmp_path / "g.jsonl")], capsys,
          f"{long}:1", "longer than 1000 bytes")
    assert not (tmp_path / "g.jsonl").exists()


# --- numbers with bounds ---------------------------------------------------------------------

HUGE = "9" * 40


@pytest.mark.parametrize("args,names", [
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--samples", "10000"], ["--samples", "64"]),
    (["generate", "ce", "--out", "{o}", "--seed", HUGE], ["--seed"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--decoding", "constrained", "--backtrack", HUGE],
     ["--backtrack"]),
    (["generate", "ce", "--out", "{o}", "--batch-size", HUGE], ["--batch-size"]),
    (["generate", "ce", "--out", "{o}", "--n", HUGE], ["--n"]),
    (["generate", "ce", "--out", "{o}", "--temperature", "inf"], ["--temperature"]),
    (["generate", "ce", "--out", "{o}", "--top-p", "nan"], ["--top-p"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--decoding", "constrained", "--programme",
      f"bathroom={HUGE}"], ["--programme", "at most 20"]),
    (["generate", "ce", "--out", "{o}", "--prompts", "{p}", "--decoding", "constrained", "--programme",
      "bathroom=1,bathroom=2"], ["bathroom", "already given"]),
    (["complete", "{p}", "--keep", "0", "--out", "{o}", "--seed", "-1"], ["--seed"]),
    (["reproduce", "--budget-minutes", "1e-9", "--out", "{t}/r"], ["--budget-minutes", "1e-9"]),
    (["reproduce", "--budget-minutes", "inf", "--out", "{t}/r"], ["--budget-minutes"]),
    (["draw", "{p}", "--out", "{t}/fig.txt"], ["fig.txt", ".png"]),
    (["export-plan", "{p}", "--format", "all", "--out", "{t}/x", "--scale-m", "1e300"], ["--scale-m", "1e300"]),
    (["plausible", "--bands", "21"], ["--bands"]),
])
def test_numbers_and_formats_are_checked_where_parsed(args, names, prompts, tmp_path, capsys):
    fill = {"o": str(tmp_path / "out.jsonl"), "t": str(tmp_path), "p": str(prompts)}
    before = sorted(p.name for p in tmp_path.iterdir())
    fails(ergoshort_main, [a.format(**fill) for a in args], capsys, *names)
    assert sorted(p.name for p in tmp_path.iterdir()) == before        # nothing written


def test_settings_must_be_finite(smoke_data, tmp_path, capsys):
    base = ["train", "--preset", "smoke", "--data", str(smoke_data), "--out", str(tmp_path / "run")]
    fails(ergoshort_main, base + ["--set", "lr=inf"], capsys, "lr", "finite")
    fails(ergoshort_main, base + ["--set", "beta=nan"], capsys, "beta", "finite")
    fails(ergoshort_main, base + ["--set", f"seed={HUGE}"], capsys, "seed")
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("setting,words", [
    ("lr=1e300", ["lr", "at most 1"]), ("weight_decay=1e300", ["weight_decay", "at most 1"]),
    ("batch_size=100000", ["batch_size", "at most"]), ("threads=100000", ["threads", "cores"]),
    ("batch_size=1000", ["batch_size", "training plans"]),
])
def test_settings_no_run_can_train_with_are_refused_before_it_starts(setting, words, smoke_data, tmp_path, capsys):
    base = ["train", "--preset", "smoke", "--data", str(smoke_data), "--out", str(tmp_path / "run")]
    fails(ergoshort_main, base + ["--set", setting], capsys, *words)


def test_a_diverging_run_stops_naming_the_step_and_keeps_finite_weights(smoke_data, tmp_path, monkeypatch):
    import torch

    from ergoshort.training import train as train_module
    real = train_module.make_objective
    calls = {"n": 0}

    def nan_at_step_3(*a, **k):
        objective = real(*a, **k)

        def f(logits, ids):
            out = objective(logits, ids)
            calls["n"] += 1
            if calls["n"] == 3:
                out.loss = out.loss * float("nan")
            return out
        return f
    monkeypatch.setattr(train_module, "make_objective", nan_at_step_3)
    cfg = train_module.make_config("smoke", {"max_steps": "6"}, data=str(smoke_data), out=str(tmp_path / "run"))
    with pytest.raises(train_module.Diverged, match="step 3"):
        train_module.train(cfg, progress=False)
    model = load_model(tmp_path / "run")           # what the run saved when it stopped
    assert all(torch.isfinite(w).all() for w in model.state_dict().values())


def test_weights_that_turned_non_finite_are_not_saved(smoke_data, tmp_path, monkeypatch):
    """An optimizer step that leaves NaN weights (what weight decay far too high did): the run
    stops at the next step's loss, saves nothing after its last checkpoint, and says so."""
    import torch

    from ergoshort.training import train as train_module
    real_step = torch.optim.AdamW.step
    calls = {"n": 0}

    def poisoned(self, *a, **k):
        out = real_step(self, *a, **k)
        calls["n"] += 1
        if calls["n"] == 3:
            with torch.no_grad():
                self.param_groups[0]["params"][0].fill_(float("nan"))
        return out
    monkeypatch.setattr(torch.optim.AdamW, "step", poisoned)
    cfg = train_module.make_config("smoke", {"max_steps": "6", "ckpt_every": "2"}, data=str(smoke_data),
                                   out=str(tmp_path / "run"))
    with pytest.raises(train_module.Diverged, match="not saved .the checkpoint of step 2 is the last saved"):
        train_module.train(cfg, progress=False)
    for folder in ("model", "checkpoint"):
        model = load_model(tmp_path / "run" / folder)
        assert all(torch.isfinite(w).all() for w in model.state_dict().values()), folder


def test_a_model_with_nan_weights_refuses_to_load(tmp_path, capsys):
    import torch
    model = load_model("ce")
    with torch.no_grad():
        next(iter(model.parameters()))[0, 0] = float("nan")
    d = save_model(model, tmp_path / "m")
    with pytest.raises(CheckpointError, match="NaN"):
        load_model(d)
    fails(ergoshort_main, ["generate", str(d), "--out", str(tmp_path / "g.jsonl")], capsys, d, "NaN")


# --- records -----------------------------------------------------------------------------

@pytest.mark.parametrize("change", [{"id": None}, {"id": ""}, {"id": ["a"]}, {"id": True}, "drop"])
def test_ids_are_strings_the_input_gives(change, tmp_path, capsys):
    d = l_shaped_plan("x").to_dict()
    if change == "drop":
        del d["id"]
    else:
        d.update(change)
    f = tmp_path / "p.jsonl"
    f.write_text(json.dumps(d) + "\n")
    fails(ergoshort_main, ["generate", "ce", "--prompts", str(f), "--out", str(tmp_path / "g.jsonl")], capsys,
          f"{f}:1", "id")
    with pytest.raises(PlanError, match="id"):
        FloorPlan.from_dict(d)
    assert FloorPlan.from_dict({**d, "id": 7}).id == "7"


def test_evaluate_of_an_empty_file_is_an_error(tmp_path, capsys):
    (tmp_path / "e.jsonl").write_text("\n")
    fails(ergoshort_main, ["evaluate", str(tmp_path / "e.jsonl"), "--json", str(tmp_path / "m.json")], capsys,
          "e.jsonl", "no plans")
    assert not (tmp_path / "m.json").exists()


def test_a_kept_room_of_one_repeated_point_is_an_error_record(tmp_path, capsys):
    d = l_shaped_plan("x").to_dict()
    d["rooms"][0]["polygon"] = [d["rooms"][0]["polygon"][0]] * 4
    f = tmp_path / "p.jsonl"
    f.write_text(json.dumps(d) + "\n")
    rc, err = run(ergoshort_main, ["complete", str(f), "--keep", "0", "--out", str(tmp_path / "c.jsonl")], capsys)
    assert rc == 0
    recs = [json.loads(line) for line in (tmp_path / "c.jsonl").read_text().splitlines()[1:]]
    assert recs[0]["error"].startswith("kept_room_invalid")


# --- resume that cannot mix ----------------------------------------------------------------

def _gen(prompts, out, *extra):
    return ["generate", "ce", "--prompts", str(prompts), "--out", str(out), "--batch-size", "2", *extra]


def test_resume_continues_only_with_the_settings_and_prompts_that_made_the_file(prompts, tmp_path, capsys):
    out = tmp_path / "g.jsonl"
    assert ergoshort_main(_gen(prompts, out, "--decoding", "sample", "--seed", "3", "--limit", "4")) == 0
    before = out.read_bytes()
    fails(ergoshort_main, _gen(prompts, out, "--decoding", "sample", "--seed", "4", "--resume"), capsys,
          out, "seed=3")
    fails(ergoshort_main, _gen(prompts, out, "--decoding", "constrained", "--seed", "3", "--resume"), capsys,
          out, "decoding='sample'")
    fails(ergoshort_main, ["generate", "ergo", "--prompts", str(prompts), "--out", str(out), "--batch-size", "2",
                           "--decoding", "sample", "--seed", "3", "--resume"], capsys, out, "weights_sha256")
    other = write_jsonl(tmp_path / "other.jsonl", [l_shaped_plan("z")])
    fails(ergoshort_main, _gen(other, out, "--decoding", "sample", "--seed", "3", "--resume"), capsys,
          out, "not among the prompts")
    moved = [p if p["id"] != "p0" else {**p, "door": [[100, 47], [110, 47]]}
             for p in map(json.loads, prompts.read_text().splitlines())]      # p0's door moved since
    edited = tmp_path / "edited.jsonl"
    edited.write_text("".join(json.dumps(p) + "\n" for p in moved))
    fails(ergoshort_main, _gen(edited, out, "--decoding", "sample", "--seed", "3", "--resume"), capsys,
          out, "another boundary or front door")
    assert out.read_bytes() == before
    assert ergoshort_main(_gen(prompts, out, "--decoding", "sample", "--seed", "3", "--resume")) == 0
    assert sorted(written_ids(out)) == [f"p{i}" for i in range(6)]
    old = tmp_path / "old.jsonl"             # a file that records no settings
    old.write_text("".join(line + "\n" for line in out.read_text().splitlines()[1:3]))
    fails(ergoshort_main, _gen(prompts, old, "--decoding", "sample", "--seed", "3", "--resume"), capsys,
          old, "records no settings")


def test_resume_refuses_a_file_decoded_under_other_room_sizes(prompts, tmp_path, capsys, monkeypatch):
    """`room-sizes` rewrote the decoder's rules between the runs: the kept plans are of the old
    rules, so the file is not continued."""
    from dataclasses import replace

    from ergoshort.decoding.room_sizes import RoomSizes
    out = tmp_path / "g.jsonl"
    assert ergoshort_main(_gen(prompts, out, "--decoding", "constrained", "--limit", "2")) == 0
    shipped = RoomSizes.load()
    relearned = replace(shipped, min_area=[a + 1 for a in shipped.min_area])
    monkeypatch.setattr(RoomSizes, "load", classmethod(lambda cls, path=None: relearned))
    fails(ergoshort_main, _gen(prompts, out, "--decoding", "constrained", "--resume"), capsys, out, "room_sizes")


def test_a_file_a_run_left_unfinished_says_so_when_evaluated(prompts, tmp_path, capsys):
    out = tmp_path / "g.jsonl"
    assert ergoshort_main(_gen(prompts, out, "--limit", "4")) == 0
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:3]))                 # the header and 2 of 4 plans: a killed run
    rc, err = run(ergoshort_main, ["evaluate", str(out)], capsys)
    assert rc == 0 and f"warning: {out}: holds 2 of the 4 plans" in err
    out.write_text(lines[0])                           # stopped before its first batch
    fails(ergoshort_main, ["evaluate", str(out)], capsys, out, "holds 0 of the 4 plans")
    out.write_text("".join(lines))
    rc, err = run(ergoshort_main, ["evaluate", str(out)], capsys)
    assert rc == 0 and "warning" not in err


def test_a_second_writer_on_one_file_is_refused(prompts, tmp_path, capsys):
    import fcntl
    out = tmp_path / "g.jsonl"
    assert ergoshort_main(_gen(prompts, out, "--limit", "2")) == 0
    before = out.read_bytes()
    with open(out, "a") as held:                  # what a running generate holds
        fcntl.flock(held.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        fails(ergoshort_main, _gen(prompts, out, "--resume"), capsys, out, "another run is writing")
        fails(ergoshort_main, _gen(prompts, out, "--force"), capsys, out, "another run is writing")
    assert out.read_bytes() == before
    assert ergoshort_main(_gen(prompts, out, "--resume")) == 0
    ids = [json.loads(line)["id"] for line in out.read_text().splitlines()[1:]]
    assert sorted(ids) == [f"p{i}" for i in range(6)]             # each id once


# --- runaway work ----------------------------------------------------------------------------

def test_sigterm_stops_every_stage_of_reproduce(splits, tmp_path):
    out = tmp_path / "res"
    cmd = [sys.executable, "-m", "ergoshort", "reproduce", "--preset", "smoke", "--budget-minutes", "10",
           "--device", "cpu", "--data", str(splits), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and not (out / "runs" / "ce" / "metrics.jsonl").exists():
        time.sleep(0.2)
    time.sleep(2)                                  # well into the first model's training
    t = time.time()
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=60)[1]
    assert time.time() - t < 20 and proc.returncode == 143, err[-2000:]
    assert "Traceback" not in err
    report = json.loads((out / "results.json").read_text())
    assert report["stopped"] == "SIGTERM" and report["stage"] == "training ce"
    assert not (out / "runs" / "ergo").exists()    # the next stage never started
    assert (out / "runs" / "ce" / "checkpoint" / "COMPLETE").exists()


def test_every_error_the_project_raises_for_a_users_input_is_reported_in_one_line():
    """Each error class of the package is a `UserError` (or an OSError): `guard.known_errors`
    reports it as one line, and a new one that is neither would surface as a traceback."""
    import importlib
    import inspect
    import pkgutil

    import ergoshort
    from ergoshort.core.errors import UserError
    from ergoshort.apps.guard import known_errors
    found = {}
    for mod in [m.name for m in pkgutil.walk_packages(ergoshort.__path__, "ergoshort.")] + ["data_prep.readers"]:
        if mod.endswith("__main__"):
            continue
        for name, cls in inspect.getmembers(importlib.import_module(mod), inspect.isclass):
            if issubclass(cls, Exception) and cls.__module__ == mod:
                found[f"{mod}.{name}"] = cls
    # SIGTERM reaching every stage, and a person's Stop in the studio: no error of the input
    signals = {"ergoshort.apps.reproduce.Stopped", "ergoshort.generation.config.Stopped"}
    assert len(found) >= 9 and signals <= set(found)
    errors = {n: c for n, c in found.items() if n not in signals}
    assert [n for n, c in errors.items() if not issubclass(c, known_errors())] == []
    assert all(issubclass(c, (UserError, OSError)) for c in errors.values())
