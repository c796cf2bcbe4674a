import random
import subprocess
import sys

from ergoshort.io.draw import draw_grid, draw_plan, save_figure
from ergoshort.core.plan import write_jsonl
from synthetic import guillotine_plan, l_shaped_plan


def test_draw_plan_paints_each_room_in_its_colour():
    ax = draw_plan(l_shaped_plan(), labels=True)
    faces = {tuple(round(c, 3) for c in p.get_facecolor()[:3]) for p in ax.patches if p.get_fill()}
    from matplotlib.colors import to_rgb
    assert {tuple(round(c, 3) for c in to_rgb(r.type.color)) for r in l_shaped_plan().rooms} <= faces


def test_grid_png_and_svg(tmp_path):
    fig = draw_grid([l_shaped_plan(), None, guillotine_plan(random.Random(0))], ncols=2, titles=["a", "b", "c"])
    out = save_figure(fig, tmp_path / "grid")
    assert [p.suffix for p in out] == [".png", ".svg"] and all(p.stat().st_size > 1000 for p in out)


def test_cli_help_lists_commands_and_draw_works(tmp_path):
    r = subprocess.run([sys.executable, "-m", "ergoshort", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "draw" in r.stdout and "demo" in r.stdout
    f = write_jsonl(tmp_path / "p.jsonl", [l_shaped_plan(), guillotine_plan(random.Random(2))])
    r = subprocess.run([sys.executable, "-m", "ergoshort", "draw", str(f), "--out", str(tmp_path / "d.png")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "d.png").stat().st_size > 1000


def test_the_legend_names_uncovered_space_only_where_a_plan_leaves_some():
    import matplotlib.pyplot as plt

    from ergoshort.io.draw import add_legend
    full = l_shaped_plan()
    gap = full.replace(rooms=full.rooms[:-1])          # the balcony's place left empty
    for plans, named in (([full], False), ([full, gap], True)):
        fig, _ = plt.subplots()
        add_legend(fig, plans)
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert ("not covered by a room" in labels) == named
        plt.close(fig)


def test_an_empty_figure_name_is_one_clear_line(tmp_path):
    src = write_jsonl(tmp_path / "p.jsonl", [l_shaped_plan("x")])
    r = subprocess.run([sys.executable, "-m", "ergoshort", "draw", str(src), "--out", ""], capture_output=True,
                       text=True)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == ["error: '': a figure needs a file name (e.g. plan.png)"]
