"""`reproduce` on the CPU with the smoke preset: a complete results folder within its budget."""
import json
import random
import subprocess
import sys

import pytest

from ergoshort.core.plan import write_jsonl
from synthetic import guillotine_plan


@pytest.mark.slow
def test_a_two_minute_cpu_reproduction_writes_a_complete_results_folder(tmp_path):
    rng = random.Random(0)
    for split, n in (("train", 200), ("valid", 16), ("test", 24)):
        write_jsonl(tmp_path / f"{split}.jsonl", [guillotine_plan(rng, rng.randrange(3, 7), f"{split}{i}") for i in range(n)])
    out = tmp_path / "results"
    cmd = [sys.executable, "-m", "ergoshort", "reproduce", "--preset", "smoke", "--budget-minutes", "2",
           "--device", "cpu", "--data", str(tmp_path), "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    report = json.loads((out / "results.json").read_text())
    assert set(report["models"]) == {"ce", "ergo"}
    for m in report["models"].values():
        assert m["steps"] > 10 and m["epochs"] > 0 and m["tokens_per_s"] > 0
        # each model stops when its share of the budget is spent (start-up aside)
        assert 0 < m["config"]["budget_minutes"] < 2 and m["seconds"] < 60 * m["config"]["budget_minutes"] + 30
    tables = json.loads((out / "table1.json").read_text())
    assert set(tables) == {"Baseline, greedy", "Baseline, constrained", "Ours, greedy", "Ours, constrained", "RPLAN"}
    assert tables["Ours, constrained"]["plans"] == 24 and tables["RPLAN"]["validity"] == 100
    for run in ("ce", "ergo"):
        assert (out / "runs" / run / "model" / "model.safetensors").exists()
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 2 and "--force" in r.stderr
