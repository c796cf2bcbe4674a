import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
os.environ.setdefault("MPLBACKEND", "Agg")
# The golden record of the decoders (golden_decoding.py) holds for one set of CPU kernels: the
# tests pin torch to AVX2's (what the record was written with), so that an AVX-512 machine adds
# in the same order and the record is checked there too, not skipped.
os.environ.setdefault("ATEN_CPU_CAPABILITY", "avx2")
# Under pytest-xdist each worker is a process: torch's default of a thread per core in every
# worker, and in the CLI subprocesses tests start, oversubscribes the cores, and OpenMP's waiting
# threads then slow everything many times over (a best-of-N test: 5.6 s alone, 158 s beside
# another worker's CLI run). One thread each, unless told otherwise.
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch
    torch.set_num_threads(int(os.environ["OMP_NUM_THREADS"]))

from ergoshort.core import paths  # noqa: E402


@pytest.fixture(scope="session")
def rplan_zip() -> Path:
    p = paths.rplan_source()
    if p is None or not p.exists():
        pytest.skip("RPLAN not available: set ERGOSHORT_RPLAN to the Tell2Design colour zip (README, Two commands)")
    return p


@pytest.fixture(scope="session")
def rplan_raw0() -> Path:
    src = paths.rplan_source()
    p = (src.parent / "raw" / "0.png") if src else None
    if p is None or not p.exists():
        pytest.skip("raw RPLAN plan 0 not available (raw/0.png beside the RPLAN zip)")
    return p


@pytest.fixture(scope="session")
def real_plans(rplan_zip, tmp_path_factory):
    """A few hundred real plans converted here (kept small so the suite stays fast)."""
    from data_prep.pipeline import prepare
    out = tmp_path_factory.mktemp("rplan")
    prepare(rplan_zip, out, limit=400, workers=1, progress=False)
    from ergoshort.core.plan import read_jsonl
    return [p for s in ("train", "valid", "test") for p in read_jsonl(out / f"{s}.jsonl")]


@pytest.fixture(scope="session")
def smoke_data(tmp_path_factory):
    """A prepared folder of synthetic plans (train 64, valid 16) for training tests."""
    import random

    from ergoshort.core.plan import write_jsonl
    from synthetic import guillotine_plan
    d = tmp_path_factory.mktemp("syn")
    rng = random.Random(0)
    write_jsonl(d / "train.jsonl", [guillotine_plan(rng, rng.randrange(3, 7), str(i)) for i in range(64)])
    write_jsonl(d / "valid.jsonl", [guillotine_plan(rng, 4, f"v{i}") for i in range(16)])
    return d
