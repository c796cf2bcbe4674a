"""`python -m ergoshort evaluate`: the paper's metrics (Table 1 columns) for plan files."""
from __future__ import annotations

import sys

from ..guard import UsageError, bounded, check_output, input_file
from .common import print_report


def _evaluate_args(p):
    p.add_argument("plans", nargs="+", type=input_file, help="one or more plans .jsonl (generated or ground truth)")
    p.add_argument("--json", default=None, help="write the metrics as JSON here ('-': standard output)")
    p.add_argument("--force", action="store_true", help="replace an existing --json file")
    p.add_argument("--protocol", choices=("paper", "strict"), default="paper",
                   help="paper (default): Table 1 as the paper's evaluation code computes it, its two bugs fixed; "
                        "strict: the rules as the paper's text states them (docs/evaluation.md)")
    g = p.add_argument_group("realism (docs/evaluation.md)")
    g.add_argument("--realism", action="store_true",
                   help="also the room-graph edit distance, room-type recall, counts and IoU, and the area and "
                        "aspect-ratio Wasserstein distances, against the real plans of --prompts")
    g.add_argument("--prompts", type=input_file, default=None, help="the real plans the files were generated from")
    g.add_argument("--ged-timeout", type=bounded(float, 0.001, 60), default=None,
                   help="seconds per graph edit distance before the best found is kept (default 0.05)")
    g.add_argument("--fid-weights", type=input_file, default=None,
                   help="a TorchScript feature network (N, 3, S, S) -> (N, D), e.g. Inception-v3 pool features "
                        "exported by you: adds fid (docs/evaluation.md)")
    g.add_argument("--fid-size", type=bounded(int, 8, 1024), default=299, help="image side for --fid-weights")


def _evaluate(a) -> int:
    from ...evaluation.metrics import evaluate, format_table, load_for_evaluation
    from ...generation.outfile import unfinished
    from ...evaluation.realism import format_realism
    if a.json and a.json != "-":
        check_output(a.json, a.force, inputs=a.plans)
    truth = _realism_truth(a)
    tables, extra = {}, {}
    for path, label in zip(a.plans, _labels(a.plans)):
        problems: list[str] = []
        plans = load_for_evaluation(path, problems, a.protocol)
        short = unfinished(path, len(plans))
        if not plans:
            raise UsageError(short or f"{path}: holds no plans to evaluate")
        if short:
            print(f"warning: {short}", file=sys.stderr)
        for p in problems[:10]:
            print(f"warning: {p} (counted as unparsable)", file=sys.stderr)
        if len(problems) > 10:
            print(f"warning: {len(problems) - 10} more malformed lines", file=sys.stderr)
        tables[label] = evaluate(plans, a.protocol)
        if truth is not None:
            extra[label] = _realism_of(a, plans, truth)
    both = {k: {**t.as_dict(), **extra.get(k, {})} for k, t in tables.items()}
    data = next(iter(both.values())) if len(both) == 1 else both
    text = format_table(tables) + (f"\n\n{format_realism(extra)}" if extra else "") + f"\n(protocol: {a.protocol})"
    return print_report(text, data, a.json)


def _realism_truth(a):
    """The real plans --realism compares with (None without --realism)."""
    from ...core.plan import read_jsonl
    if not a.realism:
        if a.prompts or a.fid_weights:
            raise UsageError("--prompts and --fid-weights belong to --realism: add it")
        return None
    if not a.prompts:
        raise UsageError("--realism compares with the real plans of the prompts: add --prompts FILE")
    if a.fid_weights:            # before the graph edit distances, which take minutes
        from ...evaluation.fid import load_network
        load_network(a.fid_weights)
    truth = read_jsonl(a.prompts)
    if not truth:
        raise UsageError(f"{a.prompts}: holds no plans")
    return truth


def _realism_of(a, plans, truth) -> dict:
    from ...evaluation.realism import GED_TIMEOUT_S, realism
    out = realism(plans, truth, a.ged_timeout or GED_TIMEOUT_S, progress=True)
    if out["realism_unmatched"]:
        print(f"warning: {out['realism_unmatched']} plans have ids that no prompt in {a.prompts} has (left out)",
              file=sys.stderr)
    if a.fid_weights:
        from ...evaluation.fid import fid
        out["fid"] = fid(plans, truth, a.fid_weights, a.fid_size)
        out["fid_weights"] = str(a.fid_weights)
    return out


def _labels(paths: list[str]) -> list[str]:
    """A column name per file: its stem, or more of its path where stems repeat.

    >>> _labels(["a/gen.jsonl", "b/gen.jsonl", "c.jsonl"])
    ['a/gen', 'b/gen', 'c']
    >>> _labels(["x.jsonl"])
    ['plans']
    """
    from pathlib import Path
    if len(paths) == 1:
        return ["plans"]
    for depth in range(1, 64):
        labels = ["/".join(Path(p).with_suffix("").parts[-depth:]) for p in paths]
        if len(set(labels)) == len(labels):
            return labels
    return [str(p) for p in paths]


COMMAND = ('evaluate', "the paper's metrics (Table 1 columns) for plan files", _evaluate_args, _evaluate)
