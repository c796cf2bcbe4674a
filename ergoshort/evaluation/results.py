"""Table 1 as published: the README's results block, written from `figures/table_results*.json`.

`make figures` runs notebook 05 (which writes the JSON files) and then `python -m ergoshort.evaluation.results`,
which replaces the text between the two markers in README.md. `--check` only compares, and the
test suite calls `check` so that a number changed by hand in the README fails a test.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .metrics import Table, format_table

BEGIN = "<!-- results:begin: written by `make figures` from figures/table_results*.json; do not edit by hand -->"
END = "<!-- results:end -->"


def read_tables(path: str | Path) -> dict[str, Table]:
    return {k: Table(**{f: (math.nan if v is None else v) for f, v in d.items()})
            for k, d in json.loads(Path(path).read_text()).items()}


def paired_line(decoding: str, pr: dict) -> str:
    """One sentence for one decoding's paired comparison (`experiment.paired_summary`)."""
    if not pr.get("prompts_both_valid"):
        return f"Paired ({decoding}): no prompt where both plans are valid and have a cost."
    base, ours = pr["baseline_cost_m"], pr["ours_cost_m"]
    # both at cost 0 (a handful of prompts, all perfect) have no ratio
    ratio = f"{ours / base:.2f} x" if base > 0 else ("both 0" if ours == 0 else "baseline 0")
    return (f"Paired ({decoding}), over the {pr['prompts_both_valid']} prompts where both plans are valid and have "
            f"a cost: baseline {base:.3f} m, ours {ours:.3f} m "
            f"({ratio}); perfect {pr['baseline_perfect_pct']:.1f}% vs "
            f"{pr['ours_perfect_pct']:.1f}%; ours lower on {pr['ours_lower_pct']:.1f}% of them, higher on "
            f"{pr['ours_higher_pct']:.1f}%.")


def render(figures: str | Path) -> str:
    """The README block (without the markers) from the figure folder's JSON files."""
    figures = Path(figures)
    tables = read_tables(figures / "table_results.json")
    paired = json.loads((figures / "table_results_paired.json").read_text())
    protocols = sorted({t.protocol for t in tables.values()})
    lines = [format_table(tables, fmt="markdown"), "",
             f"Evaluation protocol: {', '.join(protocols)} (docs/evaluation.md). Columns: greedy decoding (the paper's), "
             "constrained and best of N (docs/decoding.md); the Plans row says how many test prompts each used.", ""]
    lines += [paired_line(dec, pr) for dec, pr in paired.items()]
    if (figures / "table_realism.json").exists():
        lines += ["", *realism_lines(json.loads((figures / "table_realism.json").read_text()))]
    return "\n".join(lines).rstrip() + "\n"


def realism_lines(r: dict) -> list[str]:
    """Notebook 09's realism table and diversity line (`figures/table_realism.json`)."""
    from .realism import format_realism
    diversity = "; ".join(f"{name} {d['pairwise_dissimilarity']:.3f} pairwise dissimilarity, "
                          f"{d['distinct_sequences_pct']:.1f}% distinct room-type sequences"
                          for name, d in r["diversity"].items())
    first = next(iter(r["diversity"].values()))
    return ["Realism against the real plan of each prompt (notebook 09, docs/evaluation.md; the Plans measured "
            "row says how many plans each column scored):", "",
            format_realism(r["realism"], "markdown"), "",
            f"Diversity per boundary, {r['diversity_prompts']} prompts x {first['samples']} constrained samples at "
            f"temperature {first['temperature']:g}: {diversity}."]


def _split(text: str, readme: Path) -> tuple[str, str, str]:
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"{readme}: needs exactly one results block ({BEGIN!r} ... {END!r})")
    head, rest = text.split(BEGIN)
    body, tail = rest.split(END)
    return head, body, tail


def check(readme: str | Path, figures: str | Path) -> str | None:
    """None when the README's block is what `render` makes, else the first line that differs."""
    readme = Path(readme)
    _, body, _ = _split(readme.read_text(), readme)
    want = "\n" + render(figures)
    if body == want:
        return None
    from itertools import zip_longest
    for k, (a, b) in enumerate(zip_longest(body.splitlines(), want.splitlines(), fillvalue="")):
        if a != b:
            return f"{readme}, results block line {k}: {a!r} but the figures say {b!r}"
    return f"{readme}: results block differs from the figures in its line breaks"


def write(readme: str | Path, figures: str | Path) -> bool:
    """Rewrite the block; True when something changed."""
    from ..core.plan import atomic_write
    readme = Path(readme)
    text = readme.read_text()
    head, body, tail = _split(text, readme)
    new = head + BEGIN + "\n" + render(figures) + END + tail
    if new == text:
        return False
    atomic_write(readme, [new])
    return True


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m ergoshort.evaluation.results", description=__doc__.splitlines()[0])
    p.add_argument("--readme", default="README.md")
    p.add_argument("--figures", default="figures")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 when they differ")
    a = p.parse_args(argv)
    try:
        if a.check:
            diff = check(a.readme, a.figures)
            print(diff or f"{a.readme}: results block matches {a.figures}")
            return 1 if diff else 0
        print(f"{a.readme}: results block {'rewritten' if write(a.readme, a.figures) else 'already up to date'}")
        return 0
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
