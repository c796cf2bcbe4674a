"""Generate-and-evaluate for named models on a prompt set, cached on disk (notebooks 05-07)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core import paths
from ..evaluation.metrics import DEFAULT_PROTOCOL, Table, as_plans, evaluate
from ..core.plan import FloorPlan, Generated, read_generated


def prompts_key(prompts: Sequence[FloorPlan]) -> str:
    h = hashlib.blake2b(digest_size=6)
    for p in prompts:
        h.update(json.dumps([p.id, p.boundary, p.door.points]).encode())
    return h.hexdigest()


def generated(model_name: str, prompts: Sequence[FloorPlan], decoding: str = "greedy",
              cache: Path | None = None, batch_size: int = 64, progress: bool = True,
              samples: int = 1, **settings) -> list[Generated]:
    """Generated records for the prompts, from `build/generated` when the same model file and
    prompts were already decoded. `samples` > 1: best of N constrained samples. `settings`:
    decoder settings (`DecoderConfig` fields) over the decoding's own, sorted into one
    `GenerateConfig` here."""
    from ..generation.config import GenerateConfig
    from ..generation.generate import generate, write_generated
    from ..training.model import load_model, resolve
    config = GenerateConfig.of(decoding=decoding, batch_size=batch_size, progress=progress, samples=samples,
                               **settings)
    folder = resolve(model_name)
    weights = (folder / "model.safetensors").stat()
    how = f"best{samples}" if samples > 1 else decoding
    if samples > 1 or decoding.startswith("constrained"):
        # the decoder's settings and rule set: a changed decoder does not reuse older files
        how += "-" + config.resolved().cache_key()
    if samples > 1 or decoding.endswith("sample"):
        from ..decoding.sampling import SAMPLER_VERSION
        how += f"-s{SAMPLER_VERSION}"          # nor does a changed sampler
    tag = f"{Path(str(model_name)).name}_{how}_{len(prompts)}_{prompts_key(prompts)}_{int(weights.st_mtime)}"
    cache = cache or paths.BUILD / "generated"
    path = cache / f"{tag}.jsonl"
    if path.exists():
        recs = read_generated(path)
        # Files cached before error records kept their token ids: decode the cut-off prompts
        # again (deterministic decodings only) so that the paper protocol can read them.
        stale = [i for i, r in enumerate(recs) if r.code == "missing_eos" and not r.ids]
        if stale and samples == 1 and decoding in ("greedy", "constrained"):
            again = generate(load_model(model_name), [prompts[i] for i in stale], config)
            for i, r in zip(stale, again):
                recs[i] = r
            write_generated(path, recs)
        return recs
    recs = generate(load_model(model_name), prompts, config)
    write_generated(path, recs)
    return recs


def table_for(records: Sequence[Generated], protocol: str = DEFAULT_PROTOCOL) -> Table:
    return evaluate(as_plans(records, protocol), protocol)


def valid_and_covered(plans: Sequence[FloorPlan | None], min_coverage: float = 0.0) -> list[bool]:
    """Per plan: parsed, valid geometry, and covering at least `min_coverage` of its boundary."""
    from ..evaluation.metrics import plan_geometry
    parsed = [p for p in plans if p is not None]
    geo = iter(plan_geometry(parsed))
    out = []
    for p in plans:
        g = next(geo) if p is not None else None
        out.append(bool(g is not None and g.valid and g.coverage >= min_coverage))
    return out


def _costs(plans: Sequence[FloorPlan | None], min_coverage: float, protocol: str) -> list:
    """Per prompt, the plan's `ErgonomicCost` where it is parsed, valid and covers at least
    `min_coverage` of its boundary, else None."""
    from ..knowledge.ergonomics import ergonomic_costs
    good = valid_and_covered(plans, min_coverage)
    costs = iter(ergonomic_costs([p for p, g in zip(plans, good) if g], protocol))
    return [next(costs) if g else None for g in good]


def costs_where_valid(plans: Sequence[FloorPlan | None], min_coverage: float = 0.0,
                      protocol: str = DEFAULT_PROTOCOL):
    """Per prompt, the plan's ergonomic cost where it is parsed, valid and covers at least
    `min_coverage` of its boundary; NaN elsewhere (and where the plan has no cost)."""
    return np.array([c.total if c is not None else np.nan for c in _costs(plans, min_coverage, protocol)])


WHOLE, LIVABLE = 1, 2      # `fitness`: a whole plan; a whole plan that is livable too


def fitness(plans: Sequence[FloorPlan | None]) -> np.ndarray:
    """Per plan, how far a figure may hold it up as an example of a model's plans: 0; `WHOLE`
    (parsed, valid and overlap-free, fully covered, with a kitchen, a bathroom and a sleeping
    room); `LIVABLE` (whole, its front door into circulation, every room reached and every private
    room reached from circulation, an en-suite through its bedroom)."""
    from ..evaluation.metrics import missing_required, plan_geometry
    from ..knowledge.livability import access
    geo = iter(plan_geometry([p for p in plans if p is not None]))
    out = np.zeros(len(plans), dtype=int)
    for k, p in enumerate(plans):
        g = next(geo) if p is not None else None
        if g is not None and g.valid and g.no_overlap and g.fully_covered and not missing_required(p):
            out[k] = LIVABLE if access(p).failures == 0 else WHOLE
    return out


def fit_to_show(plans: Sequence[FloorPlan | None], livable: bool = True) -> list[bool]:
    """Per plan: whole, and (`livable`) livable too (`fitness`)."""
    return (fitness(plans) >= (LIVABLE if livable else WHOLE)).tolist()


@dataclass
class Paired:
    """The two models on the same prompts: `prompts` are the indices where both plans are valid
    (and cover `min_coverage`); `costs` the two models' `ErgonomicCost` there; `baseline` /
    `ours` their totals (NaN: no cost); `shown` (where known) whether both plans of a pair are
    fit to show (`fit_to_show`), from the two sides' `fitness`."""
    prompts: list[int]
    costs: tuple[list, list]
    shown: list[bool] | None = None
    fitness: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def baseline(self) -> np.ndarray:
        return np.array([c.total for c in self.costs[0]])

    @property
    def ours(self) -> np.ndarray:
        return np.array([c.total for c in self.costs[1]])

    @property
    def gain(self):
        """Baseline cost minus ours per pair (NaN where either has no cost)."""
        return self.baseline - self.ours

    def largest_gains(self, n: int) -> list[int]:
        """Prompt indices of the `n` pairs whose cost fell most from baseline to ours, among the
        pairs fit to show where that is known (pairs where either plan has no cost left out)."""
        g = self.gain
        order = [k for k in np.argsort(-np.nan_to_num(g, nan=-np.inf)) if not np.isnan(g[k])
                 and (self.shown is None or self.shown[k])]
        return [self.prompts[k] for k in order[:n]]


def paired(baseline: Sequence[FloorPlan | None], ours: Sequence[FloorPlan | None], min_coverage: float = 0.0,
           protocol: str = DEFAULT_PROTOCOL) -> Paired:
    cb, co = _costs(baseline, min_coverage, protocol), _costs(ours, min_coverage, protocol)
    both = [i for i, (a, b) in enumerate(zip(cb, co)) if a is not None and b is not None]
    fit = fitness([baseline[i] for i in both]), fitness([ours[i] for i in both])
    return Paired(both, ([cb[i] for i in both], [co[i] for i in both]),
                  ((fit[0] == LIVABLE) & (fit[1] == LIVABLE)).tolist(), fit)


def paired_summary(baseline: Sequence[FloorPlan | None], ours: Sequence[FloorPlan | None],
                   protocol: str = DEFAULT_PROTOCOL) -> dict:
    """Both models on the same prompts: only prompts where both plans are valid and have a cost.
    Mean cost and perfect share of each, how often ours is lower / higher, per-term means."""
    pr = paired(baseline, ours, protocol=protocol)
    ok = [k for k, (x, y) in enumerate(zip(*pr.costs)) if x.defined and y.defined]
    out: dict = {"prompts_both_valid": len(ok)}
    if not ok:
        return out
    ca, cb = [pr.costs[0][k] for k in ok], [pr.costs[1][k] for k in ok]
    a, b = np.array([c.total for c in ca]), np.array([c.total for c in cb])

    def term_mean(costs, term):
        v = [c.terms[term] for c in costs if not np.isnan(c.terms[term])]
        return float(np.mean(v)) if v else None

    out.update({"baseline_cost_m": float(a.mean()), "ours_cost_m": float(b.mean()),
                "baseline_perfect_pct": float(100 * np.mean(a == 0)), "ours_perfect_pct": float(100 * np.mean(b == 0)),
                "ours_lower_pct": float(100 * np.mean(b < a)), "ours_higher_pct": float(100 * np.mean(b > a)),
                "terms_m": {t: {"baseline": term_mean(ca, t), "ours": term_mean(cb, t)} for t in ca[0].terms}})
    return out


TEASER_PAIRS = 3      # the teaser's plan pairs (notebook 06), which figure 3 does not show again


def qualitative_groups(test: Sequence[FloorPlan], baseline: Sequence[FloorPlan | None],
                       ours: Sequence[FloorPlan | None], rows: int = 3, min_coverage: float = 0.95,
                       protocol: str = DEFAULT_PROTOCOL, teaser: int = TEASER_PAIRS) -> dict[str, list[int]]:
    """The three qualitative criteria of `criteria` (the paper's Fig. 3 rows) as prompt indices,
    best first, among the prompts where both plans are valid and cover `min_coverage`, ours is fit
    to show (`fit_to_show`), the baseline's holds the required rooms and is fully covered (its
    flaw is the example's point), and the prompt is not among the teaser's `teaser` pairs:
    inaccessible bathroom (ours has fewer bathrooms reachable only through a bedroom; ties by the
    cost gain), blind corridor (ours has less corridor-like area under 1.2 m wide), better room
    arrangement (the largest cost drops). No prompt appears in two groups."""
    from ..knowledge.criteria import blind_corridor_area, inaccessible_bathrooms
    pr = paired(baseline, ours, min_coverage, protocol)
    shown = set(pr.largest_gains(teaser))
    fit = (pr.fitness[1] == LIVABLE) & (pr.fitness[0] >= WHOLE) & np.array([i not in shown for i in pr.prompts], dtype=bool)
    bath = np.array([inaccessible_bathrooms(baseline[i]) - inaccessible_bathrooms(ours[i]) for i in pr.prompts])
    blind = np.array([blind_corridor_area(baseline[i]) - blind_corridor_area(ours[i]) for i in pr.prompts])
    gain = np.nan_to_num(pr.gain, nan=-np.inf)
    used: set[int] = set()

    def pick(order, keep) -> list[int]:
        got = [pr.prompts[k] for k in order if keep[k] and fit[k] and pr.prompts[k] not in used][:rows]
        used.update(got)
        return got
    return {"inaccessible bathroom": pick(np.lexsort((-gain, -bath)), bath > 0),
            "blind corridor": pick(np.argsort(-blind), blind > 0),
            "better room arrangement": pick(np.argsort(-gain), gain > 0)}
