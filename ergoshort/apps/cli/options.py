"""The decoding options `generate` and `complete` share, checked, and the plans they decode
written into their file (`generation.tofile`) with the command's summary."""
from __future__ import annotations

import argparse
import sys

from ...generation.config import DECODINGS
from ..guard import UsageError, bounded, device, probability, seed
from .common import AUTO_WORKERS_ROWS, MAX_BACKTRACK, MAX_BATCH, MAX_SAMPLES, MAX_WORKERS, auto_workers, model_on_device


def decoding_args(p, default: str, decoding_help: str, verb: str):
    """The decoding, sampling and output-safety arguments `generate` and `complete` share."""
    p.add_argument("--decoding", default=default, choices=list(DECODINGS), help=decoding_help)
    p.add_argument("--samples", type=bounded(int, 1, MAX_SAMPLES), default=1,
                   help=f"best of N: draw N constrained samples per prompt and keep one (see --select; 1 to {MAX_SAMPLES})")
    p.add_argument("--select", default="coverage-then-ergonomic", choices=["coverage-then-ergonomic"],
                   help="best-of-N rule: the valid plan with the largest covered share, ties to the lower ergonomic cost")
    p.add_argument("--programme", type=parse_programme, default=None, metavar="TYPE=N,TYPE>=N,TYPE<=N",
                   help="room counts the constrained decoder enforces for the whole plan, e.g. "
                        "'bathroom=2,second>=2,balcony<=1' (types: living master kitchen bathroom dining child study "
                        "second guest balcony entrance storage wall_in)")
    p.add_argument("--programme-draws", type=bounded(int, 0, MAX_SAMPLES), default=8,
                   help="samples drawn again for a prompt whose plan ended short of the programme; a prompt whose "
                        "draws all fall short gets a programme_unmet record, never a plan that breaks it "
                        f"(0 to {MAX_SAMPLES})")
    p.add_argument("--reserve", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: a room may not take the last place where a kitchen, a bathroom or a "
                        "sleeping room the plan lacks would fit (default: on for best of N, off otherwise; "
                        "docs/decoding.md)")
    p.add_argument("--keep-always", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: a room may not take the last place where a living room or a "
                        "bathroom the plan lacks would fit (default: on for constrained decoding, off for best of "
                        "N; docs/decoding.md)")
    p.add_argument("--required-first", action=argparse.BooleanOptionalAction, default=None,
                   help="constrained decodings: while the plan lacks a kitchen, a bathroom or a sleeping room and "
                        "one fits, the next room is one of them or the living room (default: on for best of N, "
                        "off otherwise; docs/decoding.md)")
    p.add_argument("--backtrack", type=bounded(int, 0, MAX_BACKTRACK), default=None, metavar="N",
                   help="constrained decodings: a plan that would end lacking a kitchen, a bathroom or a sleeping "
                        "room gives up to N of its last rooms back and writes the lacking ones first (default: 24; "
                        f"best of N: 0; at most {MAX_BACKTRACK}; docs/decoding.md)")
    p.add_argument("--batch-size", type=bounded(int, 1, MAX_BATCH), default=64, help=f"prompts a batch (1 to {MAX_BATCH})")
    p.add_argument("--workers", type=bounded(int, 1, MAX_WORKERS), default=None,
                   help=f"processes of one thread each that decode the batches in turn, on the CPU (1 to "
                        f"{MAX_WORKERS}; the same plans, but for a rare rounding tie; default: one per CPU core "
                        f"for a run of at least {AUTO_WORKERS_ROWS} rows of decoding (prompts x samples; on "
                        "Linux, where workers fork, 4 x that elsewhere) on the CPU, else 1)")
    p.add_argument("--temperature", type=bounded(float, 0, 100, low_open=True), default=None,
                   help="sampling temperature, above 0 and at most 100 (default 1.0; best of N: 0.7, which covers "
                        "more, docs/decoding.md)")
    p.add_argument("--top-p", type=probability, default=0.9)
    p.add_argument("--seed", type=seed, default=0, help="0 to 2^32 - 1")
    p.add_argument("--device", type=device, default=None, help="cpu, cuda, cuda:N (default: cuda if present)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help=f"keep the plans already in --out and {verb} the rest")
    g.add_argument("--force", action="store_true", help="replace an existing --out")


def check_programme(a) -> None:
    for flag, given in (("--programme", a.programme), ("--reserve", a.reserve), ("--keep-always", a.keep_always),
                        ("--required-first", a.required_first), ("--backtrack", a.backtrack)):
        if given and not (a.decoding.startswith("constrained") or a.samples > 1):
            raise UsageError(f"{flag} is enforced by the constrained decoder: add --decoding constrained "
                             "(or constrained-sample, or --samples N)")


def parse_programme(text: str):
    from ...knowledge.programme import Programme, ProgrammeError
    try:
        return Programme.parse(text)
    except ProgrammeError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


# options that, left out, leave the decoding's preset in place
PRESET_OPTIONS = ("temperature", "reserve", "keep_always", "required_first", "backtrack")


def generate_config(a, keep_rooms: bool = False):
    """The options as one `GenerateConfig`."""
    from ...generation.config import GenerateConfig
    given = {k: getattr(a, k) for k in PRESET_OPTIONS if getattr(a, k) is not None}
    return GenerateConfig.of(decoding=a.decoding, batch_size=a.batch_size, top_p=a.top_p, seed=a.seed,
                             samples=a.samples, select=a.select, programme=a.programme,
                             programme_draws=a.programme_draws, keep_rooms=keep_rooms, workers=a.workers, **given)


def decode_to_file(a, prompts, keep_rooms: bool = False) -> int:
    """Generate batch by batch into a.out (appending on --resume), with the CLI's progress and summary."""
    from ...generation import outfile
    from ...generation.tofile import write_plans
    from ...training.model import resolve
    model = model_on_device(a.run, a.device)
    on_cpu = next(model.parameters()).device.type == "cpu"
    if a.workers is None:
        a.workers = auto_workers(len(prompts) if prompts is not None else a.n, a.samples, on_cpu)
        if a.workers > 1:
            print(f"decoding in {a.workers} processes, one per CPU core (--workers 1: one)", file=sys.stderr)
    if a.workers > 1 and not on_cpu:
        raise UsageError(f"--workers {a.workers}: worker processes decode on the CPU, the model is on "
                         f"{next(model.parameters()).device}; use --device cpu or --workers 1")
    header = outfile.settings(a, "complete" if keep_rooms else "generate", resolve(a.run))
    written = write_plans(model, prompts, a.out, generate_config(a, keep_rooms), header,
                          n=getattr(a, "n", 0) if prompts is None else 0, resume=a.resume,
                          force=getattr(a, "force", False))
    print(written.summary(a.out))
    return 0
