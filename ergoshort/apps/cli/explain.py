"""`python -m ergoshort explain`: explain each plan's ergonomic cost: assignments, distances, closest points."""
from __future__ import annotations

import sys

from ..guard import UsageError, input_file, positive_int


def _explain_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl (generated or ground truth)")
    p.add_argument("--out", required=True, help="folder: a PNG per plan and explanations.json")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N plans")
    p.add_argument("--force", action="store_true", help="replace files that already exist")


def _explain(a) -> int:
    """Per plan: each rule's assignments, distances in metres and closest points, drawn and as JSON."""
    from ..explain import write_explanations
    from ...core.plan import read_jsonl
    errors: list[str] = []
    plans = read_jsonl(a.plans, skip_errors=True, errors=errors, limit=a.limit)
    if errors:
        print(f"skipped {len(errors)} unparsable lines (first: {errors[0]})", file=sys.stderr)
    if not plans:
        raise UsageError(f"{a.plans}: no parsable plans to explain")
    pngs, table = write_explanations(plans, a.out, a.force)
    print(f"wrote {len(pngs)} drawings and {table}")
    return 0


COMMAND = ('explain', "explain each plan's ergonomic cost: assignments, distances, closest points",
           _explain_args, _explain)
