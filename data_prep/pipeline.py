"""Whole-dataset conversion: source -> vector plans -> filters -> dedupe -> seeded split -> files."""
from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from functools import partial
from pathlib import Path

from tqdm.auto import tqdm

from ergoshort.core.plan import atomic_write
from .readers import Source, SourceError, open_source
from .vectorize import Rejected, vectorise

SPLITS = (("train", 0.90), ("valid", 0.05), ("test", 0.05))

_SOURCE: Source | None = None


def _init(source: Source):
    global _SOURCE
    source.reopen()
    _SOURCE = source


def convert_item(item: str, source: Source | None = None, drop_imperfect: bool = False) -> tuple[str, str, dict | None, str]:
    """(plan id, image digest, plan dict or None, drop reason or "")."""
    src = source or _SOURCE
    pid = Path(item).stem
    try:
        pid, cat = src.load(item)
        digest = hashlib.blake2b(cat.tobytes(), digest_size=12).hexdigest()
    except SourceError as e:
        return pid, "", None, f"unreadable: {e}"
    except Exception as e:  # a broken archive member, say
        return pid, "", None, f"unreadable: {item}: {type(e).__name__}: {e}"
    try:
        return pid, digest, vectorise(cat, pid, drop_imperfect=drop_imperfect).to_dict(), ""
    except Rejected as e:
        return pid, digest, None, e.reason
    except Exception as e:  # a bug must not lose the other 80k plans; it is counted and shown
        return pid, digest, None, f"internal_error: {type(e).__name__}: {e}"


def _convert_chunk(items: list[str], drop_imperfect: bool = False):
    return [convert_item(it, drop_imperfect=drop_imperfect) for it in items]


def split_of(digest: str, seed: int) -> str:
    """Split from a seeded hash of the image digest: copies of one image share a split, and a
    plan's split does not depend on which other plans are in the run."""
    u = int.from_bytes(hashlib.blake2b(f"{seed}:{digest}".encode(), digest_size=8).digest(), "big") / 2 ** 64
    acc = 0.0
    for name, frac in SPLITS:
        acc += frac
        if u < acc:
            return name
    return SPLITS[-1][0]


OUTPUTS = ("train.jsonl", "valid.jsonl", "test.jsonl", "dropped.jsonl", "manifest.json")   # what prepare writes


def prepare(source_path: str | Path, out: str | Path, limit: int | None = None, workers: int = 1,
            seed: int = 0, chunk: int = 64, progress: bool = True, drop_imperfect: bool = False) -> dict:
    """Convert a source into out/{train,valid,test}.jsonl, out/dropped.jsonl and out/manifest.json."""
    t0 = time.time()
    source = open_source(source_path)
    items = source.items()
    if limit is not None:
        if limit < 1:
            raise SourceError(f"limit must be at least 1, got {limit}")
        items = items[:limit]
    if not items:
        raise SourceError(f"{source_path}: holds no plans (no PNG members / records)")
    out = Path(out)
    check_targets(out)
    results, workers = _convert_all(source, items, workers, chunk, progress, drop_imperfect)

    dropped, examples, imperfect = Counter(), {}, Counter()
    splits = {name: [] for name, _ in SPLITS}
    seen_digest = Counter(d for _, d, _, _ in results if d)
    drop_lines = []
    for pid, digest, plan, reason in results:
        if plan is None:
            key = reason.split(":")[0]
            dropped[key] += 1
            examples.setdefault(key, [])
            if len(examples[key]) < 5:
                examples[key].append(pid if ":" not in reason else f"{pid} ({reason})")
            drop_lines.append(json.dumps({"id": pid, "reason": reason}) + "\n")
            continue
        if "imperfect" in plan:
            imperfect[plan["imperfect"]] += 1
        splits[split_of(digest, seed)].append(json.dumps(plan, separators=(",", ":")) + "\n")
    files = {f"{name}.jsonl": lines for name, lines in splits.items()}
    files["dropped.jsonl"] = drop_lines
    kept = sum(len(v) for v in splits.values())
    kept_digests = Counter(d for _, d, p, _ in results if p is not None)
    manifest = {
        "source": str(source_path), "source_kind": source.kind, "seed": seed,
        "total": len(results), "kept": kept, "dropped": dict(sorted(dropped.items())),
        "drop_examples": examples,
        "imperfect_kept": dict(imperfect),
        "duplicates": sum(c - 1 for c in seen_digest.values()),
        "duplicates_kept": sum(c - 1 for c in kept_digests.values()),
        "splits": {name: len(v) for name, v in splits.items()},
        "seconds": round(time.time() - t0, 1), "workers": workers,
        "sha256": {name: _digest(lines) for name, lines in files.items()},
    }
    files["manifest.json"] = [json.dumps(manifest, indent=2) + "\n"]
    swap_in(out, files)
    return manifest


def check_targets(out: Path) -> None:
    """Before any work: each of the files prepare writes is absent or a file (a folder in its
    place would stop the swap half way, a new train split beside an old test split)."""
    for name in OUTPUTS:
        target = out / name
        if target.exists() and not target.is_symlink() and not target.is_file():
            raise SourceError(f"{target}: is not a file; prepare writes its {len(OUTPUTS)} files in {out} "
                              "(move it away first)")


def swap_in(out: Path, files: dict) -> None:
    """Every file written in full in a private folder inside `out`, then each renamed into place,
    the manifest last: a failure while writing (a full disk) leaves the old splits whole."""
    from ergoshort.core.safefile import private_folder
    out.mkdir(parents=True, exist_ok=True)
    stage = private_folder(out, "prepare")
    try:
        for name, lines in files.items():
            atomic_write(stage / name, lines)
        check_targets(out)
        for name in files:
            os.replace(stage / name, out / name)
    finally:
        for left in stage.iterdir():
            left.unlink()
        stage.rmdir()


def _digest(lines) -> str:
    h = hashlib.sha256()
    for line in lines:
        h.update(line.encode("utf-8"))
    return h.hexdigest()[:16]


def mixed_files(out: Path) -> list[str]:
    """The files of a prepared folder that are not the ones its manifest was written with."""
    manifest = out / "manifest.json"
    want = json.loads(manifest.read_text()).get("sha256", {}) if manifest.is_file() else {}
    bad = []
    for name, digest in want.items():
        with open(out / name, encoding="utf-8") as f:
            if _digest(f) != digest:
                bad.append(name)
    return bad


def _convert_all(source, items: list, workers: int, chunk: int, progress: bool, drop_imperfect: bool):
    """(every item converted, in order; the worker processes used): no more processes than
    cores, nor than chunks of work to give them."""
    chunks = [items[i:i + chunk] for i in range(0, len(items), chunk)]
    results = []
    bar = tqdm(total=len(items), desc="vectorising", unit="plan", disable=not progress)
    from ergoshort.core.shards import cores
    workers = max(1, min(workers, cores(), len(chunks)))
    if workers > 1:
        with ProcessPoolExecutor(workers, initializer=_init, initargs=(source,)) as pool:
            for res in pool.map(partial(_convert_chunk, drop_imperfect=drop_imperfect), chunks):
                results += res
                bar.update(len(res))
    else:
        _init(source)
        for c in chunks:
            res = _convert_chunk(c, drop_imperfect)
            results += res
            bar.update(len(res))
    bar.close()
    return results, workers


PREPARE_ALL_FROM = 20_000   # plans: converting this many on one worker takes as long as preparing all on two


def convert_sample(split: str = "test", limit: int | None = None, workdir: str | Path | None = None):
    """About `limit` plans of one split, for readers who have RPLAN but have not run `make data`.
    A small sample is converted now into `workdir` (build/sample/<size>, one folder per size, so
    notebooks keep their own): enough plans that about `limit` fall in `split` (5% of plans are
    valid, 5% test), and only those are returned, so a test split is never mixed with training
    plans. The whole split (`limit` None) or a sample of PREPARE_ALL_FROM plans or more prepares
    every split once instead, as `make data` does (two workers, a progress bar, an estimate first),
    where every notebook finds it afterwards. Reading a prepared split is
    `ergoshort.core.paths.read_split`."""
    from ergoshort.core import paths
    from ergoshort.core.plan import read_jsonl
    paths.check_split(split)
    source = paths.rplan_source()
    if source is None:
        raise SourceError("RPLAN not found: set ERGOSHORT_RPLAN to the Tell2Design zip (see README)")
    n = (20 * limit if split != "train" else limit) if limit else None
    if n is None or n >= PREPARE_ALL_FROM:
        return _from_all_prepared(source, split, limit)
    work = Path(workdir or paths.BUILD / "sample" / str(n))
    manifest = work / "manifest.json"
    if not manifest.exists() or json.loads(manifest.read_text()).get("total") != n:
        prepare(source, work, limit=n, workers=1, progress=n >= 1000)   # a bar when it takes a while
    plans = read_jsonl(work / f"{split}.jsonl")
    return plans[:limit] if limit else plans


def _from_all_prepared(source, split: str, limit: int | None):
    """`split` from every split prepared once into the data folder (what `make data` writes)."""
    from ergoshort.core import paths
    out = paths.data_folder()
    if paths.prepared_data() is None:
        workers = min(2, os.cpu_count() or 1)
        print(f"preparing every RPLAN plan once into {out} with {workers} workers (about 5 minutes on two cores; "
              "`make data` does the same, and every notebook reads it from then on)", file=sys.stderr, flush=True)
        prepare(source, out, workers=workers, progress=True)
    return paths.read_split(split, out, limit=limit)
