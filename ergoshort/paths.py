"""Every path the project uses, in one place (showyourwork style)."""
from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FIGURES = ROOT / "figures"
BUILD = ROOT / "build"
DATA = ROOT / "data" / "rplan"          # default output of `make data` (gitignored)
RUNS = ROOT / "runs"                    # training runs (gitignored)
PRETRAINED = ROOT / "ergoshort" / "pretrained"
SHARED_RPLAN = ROOT.parent / "shared" / "rplan" / "rplan_tell2design.zip"


def rplan_source() -> Path | None:
    """Where RPLAN is: $ERGOSHORT_RPLAN, else the development copy beside the checkout, else None."""
    env = os.environ.get("ERGOSHORT_RPLAN")
    if env:
        return Path(env)
    return SHARED_RPLAN if SHARED_RPLAN.exists() else None


def prepared_data() -> Path | None:
    """A prepared data folder ($ERGOSHORT_DATA or data/rplan) if it holds the splits."""
    d = Path(os.environ.get("ERGOSHORT_DATA", DATA))
    return d if (d / "test.jsonl").exists() else None


def figure_dir(smoke: bool, publish: bool = False) -> Path:
    """Only publishing runs (`make figures`, on the prepared data) write figures/; smoke runs (CI)
    write build/figures-smoke and a reader's own runs build/figures-interactive, so neither can
    clobber the committed results."""
    if publish and smoke:
        raise ValueError("a smoke run cannot publish to figures/")
    d = FIGURES if publish else BUILD / ("figures-smoke" if smoke else "figures-interactive")
    d.mkdir(parents=True, exist_ok=True)
    return d
