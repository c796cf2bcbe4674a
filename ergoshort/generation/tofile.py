"""Plans generated into a file, batch by batch: the header that says what made it first, each
batch appended as it is finished, a resumed file continued only under the settings and prompts
that began it (`outfile`), and a stop that leaves whole lines. `generate` and `complete` on the
command line are this with their options; a notebook calls `write_plans` itself."""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

from ..core.errors import UsageError
from ..core.safefile import LinkError, open_append
from . import outfile
from .config import GenerateConfig
from .generate import append_records, iter_generate, written_ids

@dataclass
class Written:
    """What `write_plans` wrote: plans, how many parsed, how many the file held from before, and
    the decoder's counts (`rolled_back`, `given_back` per drawn plan; flaws by code)."""
    plans: int = 0
    parsed: int = 0
    kept: int = 0
    stats: dict = field(default_factory=dict)

    def summary(self, out) -> str:
        from ..core.plan import PLAN_FLAWS
        rolled, given = self.stats.get("rolled_back"), self.stats.get("given_back")
        extra = f", {sum(rolled) / len(rolled):.2f} rooms rolled back per drawn plan" if rolled else ""
        if given and any(given):
            extra += f", {sum(given) / len(given):.2f} given back for a required room"
        flawed = [f"{self.stats[c]} {c}" for c in PLAN_FLAWS if self.stats.get(c)]
        extra += f"; {', '.join(flawed)} (in the record's error)" if flawed else ""
        return (f"wrote {out}: {self.plans} plans, {self.parsed} parsed "
                f"({100 * self.parsed / max(self.plans, 1):.1f}%){extra}"
                + (f"; {self.kept} kept from before" if self.kept else ""))


def write_plans(model, prompts, out, config: GenerateConfig, header: dict, n: int = 0, resume: bool = False,
                force: bool = False) -> Written:
    """Generate `prompts` (or `n` plans from nothing) under `config` into the .jsonl `out`, whose
    first line records `header` (`outfile.settings`); with `resume`, the plans already there are
    kept and the rest written after them. `force` replaces a link at `out` with a file rather than
    writing through it (the caller checked that `out` may be replaced)."""
    ids = [p.id for p in prompts] if prompts is not None else [f"scratch-{i}" for i in range(n)]
    header = {**header, "prompts": len(ids)}
    if os.path.islink(out) and force and not resume:
        os.unlink(out)
    try:
        f = open_append(out)
    except LinkError as e:
        raise UsageError(str(e)) from None
    with f:
        outfile.lock(f, out)
        done = written_ids(out) if resume else set()
        outfile.check_resume(out, header, done, ids)
        if done:
            outfile.check_prompts_unchanged(out, prompts)
            print(f"resuming {out}: {len(done)} plans already written", file=sys.stderr)
        else:
            f.truncate(0)
            f.write(outfile.header(header))
            f.flush()           # a run stopped before its first batch leaves a file that says what it was
        written = Written(kept=len(done))
        try:
            for batch in iter_generate(model, prompts, config, n=n, stats=written.stats, skip=done):
                append_records(f, batch)
                written.plans += len(batch)
                written.parsed += sum(r.plan is not None for r in batch)
                for r in batch:
                    for code in r.flaws:
                        written.stats[code] = written.stats.get(code, 0) + 1
        except KeyboardInterrupt:
            print(f"\n{out} holds {written.plans + len(done)} finished plans; rerun with --resume to complete it",
                  file=sys.stderr)
            raise
    return written
