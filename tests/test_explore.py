"""The loss explorer's figure and the training curves: what a reader is shown."""
import math

import matplotlib

matplotlib.use("Agg")

from ergoshort.apps.explore import (auto_arrow_scale, moved, overlaps, plot_curves, plot_loss_state,
                                    vertex_gradients)  # noqa: E402
from synthetic import l_shaped_plan  # noqa: E402


def test_a_room_moved_onto_another_shows_the_overlap():
    plan = l_shaped_plan()
    assert overlaps(plan, 1) == []
    hits = overlaps(moved(plan, 1, 10, 0), 1)           # the bathroom pushed into the living room
    assert [k for k, _ in hits] == [0] and math.isclose(hits[0][1], 10 * 40 * 0.0703125 ** 2)
    fig = plot_loss_state(plan, room=1, dx=10)
    assert "overlaps room 0" in fig.axes[0].get_title()
    assert "overlaps" not in plot_loss_state(plan, room=1).axes[0].get_title()


def test_the_strongest_pull_is_drawn_an_eighth_of_the_plan():
    plan = l_shaped_plan()
    _, _, grads = vertex_gradients(moved(plan, 1, 5, 5))
    scale = auto_arrow_scale(plan, grads)
    strongest = max(math.hypot(gx, gy) for g in grads for gx, gy in g)
    xs, ys = [x for x, _ in plan.boundary], [y for _, y in plan.boundary]
    assert math.isclose(strongest * scale, 0.12 * max(max(xs) - min(xs), max(ys) - min(ys)))


def test_training_curves_leave_out_what_a_run_does_not_compute():
    ce = [{"step": s, "loss": 2.0, "ce": 2.0, "le": 0.0, "alpha": 0.0} for s in range(1, 30)]
    ergo = [{"step": s, "loss": 2.5, "ce": 2.0, "le": 7.0, "alpha": 0.2} for s in range(1, 30)]
    fig = plot_curves({"ce": ce, "ergo": ergo})
    labels = [[line.get_label() for line in a.lines] for a in fig.axes]
    assert labels[0] == ["ce train", "ergo train"] and labels[1] == labels[2] == ["ergo train"]
    assert all(a.get_ylabel() for a in fig.axes)
    assert any("not computed by ce" in t.get_text() for t in fig.axes[1].texts)
