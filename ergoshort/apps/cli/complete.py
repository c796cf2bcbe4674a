"""`python -m ergoshort complete`: keep some rooms of each plan and let the model write the rest."""
from __future__ import annotations

import sys

from ..guard import UsageError, check_output, input_file, positive_int
from .common import read_prompts
from .options import check_programme, decode_to_file, decoding_args


def _complete_args(p):
    p.add_argument("plans", type=input_file, help="plans .jsonl whose boundary, door and kept rooms start each sequence")
    p.add_argument("--keep", required=True, metavar="ROOMS",
                   help="rooms kept, by index and/or type, comma-separated: '0,2', 'kitchen,bathroom', 'living,3'")
    p.add_argument("--out", required=True, help="completed plans .jsonl")
    p.add_argument("--model", dest="run", default="ergo", help="shipped model name, run folder or model folder")
    decoding_args(p, "constrained", "constrained (default: the rest fits around the kept rooms), constrained-sample, "
                                     "or the model alone (greedy, sample)", "complete")
    p.add_argument("--limit", type=positive_int, default=None, help="only the first N plans")


def _complete(a) -> int:
    """Lock some rooms of each plan and let the model write the rest around them."""
    from ...generation.generate import kept_rooms
    check_output(a.out, a.force or a.resume, inputs=[a.plans])
    check_programme(a)
    try:
        prompts = [kept_rooms(p, a.keep) for p in read_prompts(a.plans, a.limit)]
    except ValueError as e:
        raise UsageError(str(e)) from None
    kept = sum(len(p.rooms) for p in prompts)
    print(f"keeping {kept} rooms in {len(prompts)} plans ({kept / len(prompts):.1f} a plan)", file=sys.stderr)
    return decode_to_file(a, prompts, keep_rooms=True)


COMMAND = ('complete', 'keep some rooms of each plan and let the model write the rest',
           _complete_args, _complete)
