"""What a user can get wrong on the command line, caught in one place.

- `run_command`: the one error path of every CLI (`python -m ergoshort`, `python -m data_prep`):
  a known error prints `error: <what> (<where>)` on one line and exits 2, never a traceback;
  Ctrl-C prints `interrupted` and exits 130.
- argparse types that check counts, temperatures, probabilities and devices at parse time.
- `check_output`: no command replaces what it did not create without `--force`, and no output
  may be one of the inputs.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import zipfile
from pathlib import Path


class UsageError(ValueError):
    """A request that cannot be carried out as given (the message names the item and the reason)."""


def known_errors() -> tuple[type[BaseException], ...]:
    from data_prep.readers import SourceError
    from .export import ExportError
    from .model import CheckpointError
    from .plan import PlanError
    from .tokens import ParseError
    return (UsageError, PlanError, ParseError, CheckpointError, ExportError, SourceError, OSError,
            json.JSONDecodeError, zipfile.BadZipFile, UnicodeDecodeError, RecursionError)


def message(e: BaseException) -> str:
    """One line naming the item and the reason."""
    if isinstance(e, OSError) and e.filename is not None:
        text = f"{e.filename}: {e.strerror or type(e).__name__}"
    elif isinstance(e, zipfile.BadZipFile):
        text = f"not a zip file ({e})"
    elif isinstance(e, UnicodeDecodeError):
        text = f"not UTF-8 text (byte {e.start}: {e.reason})"
    elif isinstance(e, RecursionError):
        text = "input nested too deeply to read"
    else:
        text = str(e) or type(e).__name__
    return " ".join(text.split())


def run_command(fn, args) -> int:
    try:
        return fn(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except known_errors() as e:
        print(f"error: {message(e)}", file=sys.stderr)
        return 2


# --- argparse types ------------------------------------------------------------------------

class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: `error: <what> (<prog> --help)`, exit 2."""

    def error(self, message):
        sys.stderr.write(f"error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)


def _number(kind, text, name):
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {name}, got {text!r}") from None


def positive_int(text: str) -> int:
    v = _number(int, text, "a whole number")
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {v}")
    return v


def non_negative_int(text: str) -> int:
    v = _number(int, text, "a whole number")
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {v}")
    return v


def positive_float(text: str) -> float:
    v = _number(float, text, "a number")
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def probability(text: str) -> float:
    """In (0, 1], as top-p is."""
    v = _number(float, text, "a number")
    if not 0 < v <= 1:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text!r}")
    return v


def device(text: str) -> str:
    """A torch device that exists here: cpu, cuda, cuda:N, mps."""
    import torch
    try:
        dev = torch.device(text)
    except (RuntimeError, ValueError):
        raise argparse.ArgumentTypeError(f"unknown device {text!r} (use cpu, cuda, cuda:N or mps)") from None
    if dev.type == "cuda":
        if not torch.cuda.is_available():
            raise argparse.ArgumentTypeError(f"device {text!r}: no CUDA GPU here (use cpu)")
        if dev.index is not None and dev.index >= torch.cuda.device_count():
            raise argparse.ArgumentTypeError(f"device {text!r}: only {torch.cuda.device_count()} GPUs here")
    elif dev.type == "mps" and not torch.backends.mps.is_available():
        raise argparse.ArgumentTypeError(f"device {text!r}: MPS is not available here (use cpu)")
    elif dev.type not in ("cpu", "cuda", "mps"):
        raise argparse.ArgumentTypeError(f"device {text!r}: use cpu, cuda, cuda:N or mps")
    return text


def input_file(text: str) -> str:
    """An existing regular file (a folder or a missing path is named at parse time)."""
    p = Path(text)
    if not p.exists():
        raise argparse.ArgumentTypeError(f"{text}: no such file")
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{text}: is a folder, expected a file")
    return text


# --- outputs ---------------------------------------------------------------------------------

def same_path(a, b) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def has_content(p: Path) -> bool:
    if p.is_dir():
        return any(p.iterdir())
    return p.exists() and p.stat().st_size > 0


def check_output(path, force: bool = False, inputs=(), what: str = "output") -> Path:
    """Refuse an output that is one of the inputs, or that exists with content, unless `force`
    (an input is refused even with `force`: reading and writing one file loses it)."""
    p = Path(path)
    for i in inputs:
        if i is not None and same_path(i, p):
            raise UsageError(f"{p}: the {what} is also an input; choose another path")
    if has_content(p) and not force:
        kind = "folder" if p.is_dir() else "file"
        raise UsageError(f"{p}: {kind} exists and is not empty; --force replaces it")
    if p.exists() and not p.is_dir() and not os.access(p, os.W_OK):
        raise UsageError(f"{p}: not writable")
    return p
