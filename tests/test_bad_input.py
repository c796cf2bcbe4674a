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
from ergoshort import paths
from ergoshort.cli import main as ergoshort_main
from ergoshort.generate import generate, prompt_problem, written_ids
from ergoshort.model import CheckpointError, load_model, save_model
from ergoshort.plan import FloorPlan, FrontDoor, PlanError, canonical_polygon, write_jsonl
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
    from ergoshort.train import make_config, train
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
    lines = out.read_text().splitlines()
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
    from ergoshort.metrics import evaluate, load_for_evaluation
    from ergoshort.plan import read_jsonl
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
