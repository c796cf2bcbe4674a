"""The commands a user runs, end to end on the shipped models, as subprocesses: demo, then
generate -> evaluate -> export-plan on the demo's own boundaries."""
import json
import subprocess
import sys

import pytest

from ergoshort.apps.demo import demo_prompts
from ergoshort.io.export import FORMATS
from ergoshort.core.plan import read_generated, write_jsonl


def run(*args, timeout=600):
    r = subprocess.run([sys.executable, "-m", "ergoshort", *map(str, args)], capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{args[0]} failed: {r.stderr[-2000:]}"
    return r


@pytest.mark.slow
def test_demo_runs_and_draws(tmp_path):
    out = tmp_path / "demo.png"
    r = run("demo", "--out", out, "--n", "1", "--eval-limit", "8")
    assert out.stat().st_size > 10_000 and "Parsability [%]" in r.stdout and "wrote" in r.stdout
    assert "ergonomic (ergo), constrained" in r.stdout      # the decoder the project stands behind, beside greedy


@pytest.mark.slow
def test_generate_evaluate_export_on_shipped_models(tmp_path):
    prompts = tmp_path / "prompts.jsonl"
    write_jsonl(prompts, demo_prompts())
    gen = tmp_path / "gen.jsonl"
    run("generate", "ergo", "--prompts", prompts, "--decoding", "constrained", "--out", gen)
    recs = read_generated(gen)
    assert [r.id for r in recs] == [p.id for p in demo_prompts()]
    parsed = [r for r in recs if r.plan is not None]
    assert parsed, "the shipped model parsed none of the demo boundaries"
    metrics = tmp_path / "m.json"
    r = run("evaluate", gen, "--json", metrics)
    m = json.loads(metrics.read_text())
    assert m["plans"] == len(recs) and m["validity"] == 100.0 and m["no_overlap"] == 100.0   # constrained
    assert "(protocol: paper)" in r.stdout
    exported = tmp_path / "export"
    run("export-plan", gen, "--format", "all", "--out", exported)
    files = sorted(p.relative_to(exported) for p in exported.rglob("*") if p.is_file())
    assert len(files) == len(FORMATS) * len(parsed)
