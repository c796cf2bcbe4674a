"""What a user can get wrong on the command line, caught in one place.

- `run_command`: the one error path of every CLI (`python -m ergoshort`, `python -m data_prep`):
  a known error prints `error: <what> (<where>)` on one line and exits 2, never a traceback;
  Ctrl-C prints `interrupted` and exits 130.
- argparse types that check counts, temperatures, probabilities and devices at parse time.
- `check_output`: no command replaces what it did not create without `--force`, no output may be
  one of the inputs, and a device, a FIFO or a socket is never taken for an empty file.
- argparse types over `values.number`, the one check of a numeric value's finiteness and range.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import zipfile
from pathlib import Path

from ..core.errors import UsageError, UserError  # noqa: F401  (UsageError: the commands' own error)
from ..core.values import MAX_COUNT, MAX_SEED, number  # noqa: F401  (re-exported for the commands)
from ..core.safefile import refuse_link_folder, special_kind  # noqa: F401  (special_kind: re-exported for the CLI's checks)


def known_errors() -> tuple[type[BaseException], ...]:
    """The errors a command reports in one line: the project's own (`errors.UserError`: importing
    it loads nothing heavy, so a refusal does not wait for torch) and those of files."""
    return (UserError, OSError, json.JSONDecodeError, zipfile.BadZipFile, UnicodeDecodeError, RecursionError)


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
    text = " ".join(text.split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


MAX_MESSAGE = 400     # a line a terminal shows whole; a longer one quotes a value that is its own error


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


def bounded(kind, lo=None, hi=None, low_open: bool = False):
    """An argparse type: `kind` within [lo, hi] (with `low_open`, above lo). The option's --help
    states the bounds."""
    def parse(text: str):
        v = number(text, kind, lo, hi, name="value")
        if low_open and v <= lo:
            raise UsageError(f"value: must be above {lo}, got {text!r}")
        return v

    def checked(text: str):
        try:
            return parse(text)
        except UsageError as e:
            raise argparse.ArgumentTypeError(str(e).removeprefix("value: ")) from None
    checked.__name__ = kind.__name__      # argparse names the type in its own messages
    return checked


# the bounds of the shared options: large enough for any real run, small enough that a typo is caught
positive_int = bounded(int, 1, MAX_COUNT)
non_negative_int = bounded(int, 0, MAX_COUNT)
seed = bounded(int, 0, MAX_SEED)
positive_float = bounded(float, 0, None, low_open=True)
probability = bounded(float, 0, 1, low_open=True)     # in (0, 1], as top-p is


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
    kind = special_kind(p)
    if kind:
        raise argparse.ArgumentTypeError(f"{text}: is a {kind}, expected a regular file")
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


def check_output(path, force: bool = False, inputs=(), what: str = "output", folder: bool = False) -> Path:
    """Refuse an output that is one of the inputs, or that exists with content, unless `force`
    (an input is refused even with `force`: reading and writing one file loses it). A device, a
    FIFO or a socket is refused as a file unless `force` (then it is written into, never replaced:
    `plan.atomic_write`), and always as a `folder`."""
    p = Path(path)
    if folder:
        refuse_link_folder(p, what)
    if p.is_symlink() and not folder:
        if not force:
            raise UsageError(f"{p}: is a symbolic link; --force replaces the link with a file (never writing "
                             "through it)")
        return p
    kind = special_kind(p)
    if kind and (folder or not force):
        hint = "" if folder else "; --force writes into it"
        raise UsageError(f"{p}: is a {kind}, not a {'folder' if folder else 'regular file'}{hint}")
    if folder and p.exists() and not p.is_dir():
        raise UsageError(f"{p}: exists and is not a folder (the {what} is a folder)")
    if not folder and p.is_dir():
        raise UsageError(f"{p}: is a folder; the {what} is a file (name one inside it)")
    for i in inputs:
        if i is not None and same_path(i, p):
            raise UsageError(f"{p}: the {what} is also an input; choose another path")
    if has_content(p) and not force:
        kind = "folder" if p.is_dir() else "file"
        raise UsageError(f"{p}: {kind} exists and is not empty; --force replaces it")
    if p.exists() and not p.is_dir() and not os.access(p, os.W_OK):
        raise UsageError(f"{p}: not writable")
    return p
