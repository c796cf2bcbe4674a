"""`python -m ergoshort diversity`: per boundary, how different a model's constrained samples are."""
from __future__ import annotations

from ..guard import bounded, check_output, input_file, positive_int, seed
from .common import MAX_BATCH, MAX_SAMPLES, fmt, print_report, read_prompts


def _diversity_args(p):
    p.add_argument("run", help="a shipped model name (ergo, ce), a run folder or a model folder")
    p.add_argument("--prompts", type=input_file, required=True, help="plans .jsonl whose boundary + door are drawn for")
    p.add_argument("--limit", type=positive_int, default=200, help="the first N prompts (default 200)")
    p.add_argument("--samples", type=bounded(int, 2, MAX_SAMPLES), default=8,
                   help=f"constrained samples per prompt (2 to {MAX_SAMPLES})")
    p.add_argument("--temperature", type=bounded(float, 0, 100, low_open=True), default=1.0,
                   help="sampling temperature: compare models at the same one (default 1.0)")
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=64)
    p.add_argument("--json", default=None, help="write the measures as JSON here ('-': standard output)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")


def _diversity(a) -> int:
    """Per boundary, how different a model's constrained samples are (docs/evaluation.md)."""
    from ...generation.draws import diversity
    from ...training.model import load_model
    if a.json and a.json != "-":
        check_output(a.json, a.force, inputs=[a.prompts])
    prompts = read_prompts(a.prompts, a.limit)
    d = diversity(load_model(a.run), prompts, a.samples, a.seed, a.temperature, a.batch_size)
    d["model"] = str(a.run)
    text = (f"{a.run}: {d['prompts_measured']} of {d['prompts']} prompts, {a.samples} samples each at temperature "
            f"{a.temperature:g} ({d['parsed_pct']:.1f}% parsed): pairwise dissimilarity "
            f"{fmt(d['pairwise_dissimilarity'])}, distinct room-type sequences {fmt(d['distinct_sequences_pct'])}%")
    return print_report(text, d, a.json)


COMMAND = ('diversity', "per boundary, how different a model's constrained samples are",
           _diversity_args, _diversity)
