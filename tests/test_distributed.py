"""Multi-process training on this CPU (gloo, two processes through torchrun, which Accelerate
picks up): both processes stay in step, one checkpoint is written, resuming works, and the result
equals a one-process run with the same global batch and learning rate."""
import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from ergoshort.training.model import load_model


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def train(data, out, steps, processes, digest):
    torchrun = Path(sys.executable).parent / "torchrun"
    args = ["-m", "ergoshort", "train", "--preset", "smoke", "--data", str(data), "--out", str(out),
            "--set", f"max_steps={steps}"]
    cmd = ([str(torchrun), "--nproc_per_node", str(processes), "--master_port", str(free_port())] if processes > 1
           else [sys.executable]) + args
    env = {**os.environ, "ERGOSHORT_WEIGHT_DIGEST": str(digest), "OMP_NUM_THREADS": "1"}
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return [Path(f"{digest}.{k}").read_text().split() for k in range(processes)]


@pytest.mark.slow
def test_two_processes_in_step_one_checkpoint_resume_and_equal_to_one_process(smoke_data, tmp_path):
    data = smoke_data
    run = tmp_path / "two"
    ranks = train(data, run, 8, 2, tmp_path / "d8")
    assert ranks[0] == ranks[1] and ranks[0][0] == "8"                       # same step, same weights
    assert (run / "checkpoint" / "COMPLETE").read_text() == "8" and not (run / "checkpoint.tmp").exists()
    log = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if "loss" in r] == [4, 8]                 # one writer: no line twice
    ranks = train(data, run, 12, 2, tmp_path / "d12")                        # resume on both processes
    assert ranks[0] == ranks[1] and ranks[0][0] == "12"
    log = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log if "loss" in r] == [4, 8, 12]
    one = tmp_path / "one"                                                   # the same schedule on one process
    train(data, one, 8, 1, tmp_path / "o8")
    train(data, one, 12, 1, tmp_path / "o12")
    a, b = load_model(one).state_dict(), load_model(run).state_dict()
    assert max(float((a[k] - b[k]).abs().max()) for k in a) < 1e-4          # same global batch and LR
