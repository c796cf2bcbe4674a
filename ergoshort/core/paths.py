"""Every path the project uses, in one place (showyourwork style)."""
from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ROOT / "figures"
BUILD = ROOT / "build"
DATA = ROOT / "data" / "rplan"          # default output of `make data` (gitignored)
RUNS = ROOT / "runs"                    # training runs (gitignored)
PRETRAINED = ROOT / "ergoshort" / "pretrained"
SHARED_RPLAN = ROOT.parent / "shared" / "rplan" / "rplan_tell2design.zip"
SHARED_DRAWINGS = ROOT.parent / "shared" / "drawings"    # real drawings for the corpus test (not in git)


def drawings_folder() -> Path:
    """Where the corpus of real drawings is: $ERGOSHORT_DRAWINGS, else beside the checkout
    (tests/corpus/README.md; `python tests/corpus/fetch.py` fills it)."""
    env = os.environ.get("ERGOSHORT_DRAWINGS")
    return Path(env) if env else SHARED_DRAWINGS


def rplan_source() -> Path | None:
    """Where RPLAN is: $ERGOSHORT_RPLAN, else the development copy beside the checkout, else None."""
    env = os.environ.get("ERGOSHORT_RPLAN")
    if env:
        return Path(env)
    return SHARED_RPLAN if SHARED_RPLAN.exists() else None


SPLITS = ("train", "valid", "test")


class MissingData(FileNotFoundError):
    """A prepared split that is not there; the message says how to make it."""


def data_folder() -> Path:
    """The prepared data folder: $ERGOSHORT_DATA, else data/rplan (where `make data` writes)."""
    return Path(os.environ.get("ERGOSHORT_DATA", DATA))


def prepared_data() -> Path | None:
    """The prepared data folder if it holds the splits."""
    d = data_folder()
    return d if (d / "test.jsonl").exists() else None


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    return split


def split_file(split: str, folder: str | Path | None = None) -> Path:
    """`folder`/<split>.jsonl (default folder: `data_folder()`), which must exist: one split, never
    a mixture. A missing one raises MissingData (an OSError: the CLI prints it as one line)
    saying how to prepare it."""
    check_split(split)
    folder = Path(folder) if folder is not None else data_folder()
    f = folder / f"{split}.jsonl"
    if not f.is_file():
        raise MissingData(f"{f}: no prepared {split} split; run `make data` (or "
                          f"`python -m data_prep rplan --source SOURCE --out {folder}`, SOURCE the RPLAN zip or folder)")
    return f


def read_split(split: str, folder: str | Path | None = None, limit: int | None = None) -> list:
    """The plans of one prepared split (see `split_file`), the first `limit` of them."""
    from .plan import read_jsonl
    return read_jsonl(split_file(split, folder), limit=limit)


def figure_dir(smoke: bool, publish: bool = False) -> Path:
    """Only publishing runs (`make figures`, on the prepared data) write figures/; smoke runs (CI)
    write build/figures-smoke and a reader's own runs build/figures-interactive, so neither can
    clobber the committed results."""
    if publish and smoke:
        raise ValueError("a smoke run cannot publish to figures/")
    d = FIGURES if publish else BUILD / ("figures-smoke" if smoke else "figures-interactive")
    d.mkdir(parents=True, exist_ok=True)
    return d
