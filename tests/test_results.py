"""The README's results block is what `make figures` wrote from figures/table_results*.json."""
from pathlib import Path

import pytest

from ergoshort.evaluation import results

ROOT = Path(__file__).resolve().parents[1]


def test_readme_results_match_the_figures():
    diff = results.check(ROOT / "README.md", ROOT / "figures")
    assert diff is None, f"{diff}; run `python -m ergoshort.evaluation.results` (make figures does)"


def test_a_number_changed_by_hand_is_caught(tmp_path):
    text = (ROOT / "README.md").read_text()
    head, body, tail = results._split(text, ROOT / "README.md")
    line = next(ln for ln in body.splitlines() if ln.startswith("| Validity"))
    cells = line.split("|")
    cells[2] = " 99.9 " if cells[2].strip() != "99.9" else " 99.8 "
    edited = tmp_path / "README.md"
    edited.write_text(head + results.BEGIN + body.replace(line, "|".join(cells)) + results.END + tail)
    diff = results.check(edited, ROOT / "figures")
    assert diff is not None and "Validity" in diff
    assert results.main(["--readme", str(edited), "--figures", str(ROOT / "figures"), "--check"]) == 1
    assert results.write(edited, ROOT / "figures") and results.check(edited, ROOT / "figures") is None
    assert not results.write(edited, ROOT / "figures")           # already up to date


def test_a_readme_without_the_block_is_a_clear_error(tmp_path):
    bare = tmp_path / "README.md"
    bare.write_text("# nothing here\n")
    with pytest.raises(ValueError, match="results block"):
        results.check(bare, ROOT / "figures")
    assert results.main(["--readme", str(bare), "--figures", str(ROOT / "figures"), "--check"]) == 2


def test_a_paired_line_with_a_baseline_at_no_cost_has_no_ratio():
    pr = {"prompts_both_valid": 3, "baseline_cost_m": 0.0, "ours_cost_m": 0.0, "baseline_perfect_pct": 100.0,
          "ours_perfect_pct": 100.0, "ours_lower_pct": 0.0, "ours_higher_pct": 0.0}
    assert "(both 0)" in results.paired_line("best of 8", pr)
    assert "(baseline 0)" in results.paired_line("best of 8", {**pr, "ours_cost_m": 0.5})
    assert "(0.50 x)" in results.paired_line("greedy", {**pr, "baseline_cost_m": 1.0, "ours_cost_m": 0.5})
