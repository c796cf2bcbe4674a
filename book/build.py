"""Build the companion book: python book/build.py [--notebooks DIR] [--out DIR]

Gathers book/conf.py, book/index.md and book/_static, the README, docs/*.md, figures/ and the executed
notebooks (notebooks/executed/, written by `make figures`) into build/book-src, laid out as in
the repository so that their relative links hold, and runs Sphinx (myst-nb) on it into
build/book. Nothing is executed and nothing is fetched: the site opens from disk.
"""
from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def gather(notebooks: Path, src: Path) -> list[str]:
    """The source tree; returns the notebooks it holds."""
    if src.exists():
        shutil.rmtree(src)                   # build/book-src is this script's own
    src.mkdir(parents=True)
    for name in ("conf.py", "index.md"):
        shutil.copy(ROOT / "book" / name, src / name)
    shutil.copytree(ROOT / "book" / "_static", src / "_static")
    shutil.copy(ROOT / "README.md", src / "README.md")
    shutil.copytree(ROOT / "docs", src / "docs")
    shutil.copytree(ROOT / "figures", src / "figures")
    (src / "notebooks" / "executed").mkdir(parents=True)      # where the README links them
    found = sorted(p.name for p in notebooks.glob("[0-9][0-9]_*.ipynb") if not p.name.endswith(".src.ipynb"))
    for name in found:
        shutil.copy(notebooks / name, src / "notebooks" / "executed" / name)
    return found


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--notebooks", type=Path, default=ROOT / "notebooks" / "executed")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "book")
    a = ap.parse_args(argv)
    expected = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.py"))
    found = gather(a.notebooks, ROOT / "build" / "book-src")
    missing = [n for n in expected if f"{n}.ipynb" not in found]
    if missing:
        print(f"error: {a.notebooks}: no executed {', '.join(missing)} (make figures writes them)", file=sys.stderr)
        return 2
    from sphinx.cmd.build import build_main
    code = build_main(["-b", "html", "-q", "-W", "--keep-going", str(ROOT / "build" / "book-src"), str(a.out)])
    if code == 0:
        print(f"wrote {a.out / 'index.html'}")
    return code


if __name__ == "__main__":
    raise SystemExit(main())
