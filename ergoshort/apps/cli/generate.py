"""`python -m ergoshort generate`: generate plans from a trained model (greedy, sample, constrained or best of N)."""
from __future__ import annotations

from ..guard import UsageError, bounded, check_output, input_file, positive_int
from .common import fit_outline, outline_args, read_prompts
from .options import check_programme, decode_to_file, decoding_args


def _generate_args(p):
    p.add_argument("run", help="a shipped model name (ergo, ce), a run folder or a model folder")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--prompts", type=input_file, default=None,
                     help="plans .jsonl whose boundary + door start each sequence (omit for whole plans from nothing)")
    src.add_argument("--boundary", type=input_file, default=None,
                     help="an outline drawn in DXF, GeoJSON, SVG or IFC, fitted to the grid as `design` does "
                          "(docs/import.md)")
    outline_args(p)
    p.add_argument("--n", type=bounded(int, 1, 100_000), default=16,
                   help="plans from nothing when there are no prompts (1 to 100000)")
    p.add_argument("--out", required=True, help="generated plans .jsonl, written batch by batch")
    decoding_args(p, "greedy", "greedy (the paper's protocol), sample, constrained (greedy under the validity masks) "
                                "or constrained-sample", "generate")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N prompts")


def _generate(a) -> int:
    check_output(a.out, a.force or a.resume, inputs=[a.prompts or a.boundary])
    if (a.decoding.startswith("constrained") or a.samples > 1) and a.prompts is None and a.boundary is None:
        raise UsageError("constrained decoding and --samples need --prompts or --boundary (boundary + door)")
    check_programme(a)
    if a.boundary:
        fitted = fit_outline(a, a.boundary)
        prompts = [fitted.prompt]
    else:
        prompts = read_prompts(a.prompts, a.limit) if a.prompts else None
    return decode_to_file(a, prompts)


COMMAND = ('generate', 'generate plans from a trained model (greedy, sample, constrained or best of N)',
           _generate_args, _generate)
