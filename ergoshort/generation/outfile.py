"""A generated-plans file while `generate` or `complete` writes it: the settings it records,
the lock that keeps a second writer out, and the checks `--resume` makes so that one file never
mixes decodings.

The first line of the file is `{"ergoshort_settings": {...}}` (docs/formats.md): the command,
the model's weights' digest, the decoding and its options, the seed, the batch size (recorded,
not compared: no plan depends on it), the decoder's rule set, a digest of its room sizes, the
sampler's version and how many prompts the run was asked for (an unfinished file says so when it
is evaluated). Readers of plans skip it (`plan.iter_records`).
"""
from __future__ import annotations

import fcntl
import hashlib
import json
from pathlib import Path

from ..core.errors import UsageError
from ..core.plan import SETTINGS_KEY, read_settings

# settings that must agree for a resumed file to hold one decoding; the model's name or path
# may differ where its weights do not, and the batch size changes no plan (`decoding.sampling`)
COMPARED = ("command", "weights_sha256", "decoding", "samples", "select", "programme", "programme_draws",
            "reserve", "keep_always", "required_first", "backtrack", "temperature", "top_p", "seed", "keep", "n", "rules",
            "room_sizes", "sampler")


def weights_digest(model_dir: str | Path) -> str:
    h = hashlib.sha256()
    with open(Path(model_dir) / "model.safetensors", "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


def settings(a, command: str, model_dir: Path) -> dict:
    """What made a file, from the parsed arguments of `generate` or `complete`."""
    from ..decoding.config import RULESET_VERSION
    from ..decoding.sampling import SAMPLER_VERSION
    s = {"command": command, "model": str(a.run), "weights_sha256": weights_digest(model_dir),
         "decoding": a.decoding, "samples": a.samples, "select": a.select,
         "programme": str(a.programme) if a.programme else None, "programme_draws": a.programme_draws,
         "reserve": a.reserve, "keep_always": a.keep_always, "required_first": a.required_first, "backtrack": a.backtrack,
         "temperature": a.temperature, "top_p": a.top_p, "seed": a.seed, "batch_size": a.batch_size,
         "keep": getattr(a, "keep", None), "n": None if getattr(a, "prompts", True) else a.n,
         "rules": RULESET_VERSION, "room_sizes": room_sizes_digest(), "sampler": SAMPLER_VERSION}
    return json.loads(json.dumps(s))      # as it reads back


def room_sizes_digest() -> str:
    """The decoder's room-size rules as they are now (`room-sizes` rewrites them): two files
    decoded under different sizes hold plans of two rule sets."""
    from ..decoding.room_sizes import RoomSizes
    text = json.dumps(RoomSizes.load().to_dict(), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def unfinished(path, n_plans: int) -> str | None:
    """Why a file holds fewer plans than its run was asked for (a killed run), or None."""
    asked = (read_settings(path) or {}).get("prompts")
    if isinstance(asked, int) and n_plans < asked:
        return (f"{path}: holds {n_plans} of the {asked} plans its run was asked for (stopped early?); "
                "generate --resume finishes it")
    return None


def header(s: dict) -> str:
    return json.dumps({SETTINGS_KEY: s}, separators=(",", ":")) + "\n"


def lock(f, path) -> None:
    """An exclusive lock on the open output file for as long as it is open; a second writer is
    refused at once rather than writing every plan again."""
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise UsageError(f"{path}: another run is writing this file; wait for it, or choose another --out") from None


def check_resume(path, s: dict, done: set[str], ids: list[str]) -> None:
    """`--resume` continues a file only with the settings that made it, and only with its prompts."""
    if not done:
        return
    old = read_settings(path)
    if old is None:
        raise UsageError(f"{path}: records no settings (an older file, or not one of generate's); "
                         "--force starts it again")
    for key in COMPARED:
        if old.get(key) != s.get(key):
            raise UsageError(f"{path}: was written with {key}={old.get(key)!r}, not {s.get(key)!r}; "
                             "--resume continues with the same settings only (or --force starts again)")
    stray = sorted(done - set(ids))
    if stray:
        raise UsageError(f"{path}: holds {len(stray)} plans whose ids are not among the prompts "
                         f"(first: {stray[0]!r}); --resume needs the same prompts")


def check_prompts_unchanged(path, prompts) -> None:
    """Each plan `--resume` keeps was decoded from the prompt of its id as it is now: the same
    boundary and front door (a prompts file edited between the runs would else mix plans of two
    outlines under one id)."""
    from ..core.plan import read_generated
    from ..core.tokens import encode_ids
    prompt_ids = lambda p: encode_ids(p, rooms=False, eos=False)  # noqa: E731  (the boundary and door, as decoded)
    if prompts is None:
        return
    by_id = {p.id: p for p in prompts}
    for rec in read_generated(path):
        want = by_id.get(rec.id)
        if rec.plan is None or want is None:
            continue
        if prompt_ids(rec.plan) != prompt_ids(want):
            raise UsageError(f"{path}: the plan of {rec.id!r} was decoded from another boundary or front door than "
                             "the prompt of that id now; --resume needs the same prompts (--force starts again)")
