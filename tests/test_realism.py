"""Realism, diversity and FID on tiny plans whose values are worked out by hand.

Units: the grid's 256 units are 18 m, so one unit is 18/256 m and a 64 x 64 room is 20.25 m2.
Plan A: a 128 x 64 flat, the living room on the left half, the kitchen on the right; the front
door in the living room's bottom wall. B: A with a bathroom for the kitchen. C: A with the
kitchen's top half a bathroom.
"""
import json
import math

import networkx as nx
import pytest

from ergoshort.apps.cli import main as ergoshort_main
from ergoshort.evaluation.diversity import per_prompt, summarise
from ergoshort.core.plan import FloorPlan, FrontDoor, Room, RoomType, write_jsonl
from ergoshort.evaluation.realism import (ged_lower_bound, ged_upper_bound, graph_distance, raster_iou,
                                          realism, room_graph, type_raster)

L, K, B = RoomType.LIVING, RoomType.KITCHEN, RoomType.BATHROOM


def rect(x0, y0, x1, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def plan(rooms, pid="a"):
    return FloorPlan(rect(0, 0, 128, 64), FrontDoor((8, 0), (20, 0)), tuple(Room(t, rect(*r)) for t, r in rooms), pid)


A = plan([(L, (0, 0, 64, 64)), (K, (64, 0, 128, 64))])
B_ = plan([(L, (0, 0, 64, 64)), (B, (64, 0, 128, 64))])
C = plan([(L, (0, 0, 64, 64)), (K, (64, 0, 128, 32)), (B, (64, 32, 128, 64))])


def test_room_graphs_join_rooms_that_share_a_door_wide_wall_and_the_front_door():
    g = room_graph(C)
    assert {n: d["type"] for n, d in g.nodes(data=True)} == {0: 0, 1: 2, 2: 3, "door": -1}
    assert {frozenset(e) for e in g.edges} == {frozenset(e) for e in [(0, 1), (0, 2), (1, 2), ("door", 0)]}
    # a wall of 10 units (0.70 m) is narrower than a door: no edge
    short = plan([(L, (0, 0, 64, 64)), (K, (64, 54, 128, 64))])
    assert {frozenset(e) for e in room_graph(short).edges} == {frozenset(("door", 0))}


def test_graph_edit_distances_by_hand():
    a, b, c = room_graph(A), room_graph(B_), room_graph(C)
    assert graph_distance(a, a) == (0.0, False)
    assert graph_distance(a, b)[0] == 1.0          # the kitchen becomes a bathroom
    assert graph_distance(a, c)[0] == 3.0          # a bathroom and its two walls come
    assert ged_lower_bound(a, c) == ged_upper_bound(a, c) == 3.0


def test_the_search_between_the_bounds_matches_networkx_and_a_timeout_keeps_a_bound():
    g1 = nx.Graph([(0, 1), (1, 2), (2, 3), (3, 0), (0, "door")])
    g2 = nx.Graph([(0, 1), (1, 2), (0, 2), (2, 3), (3, "door")])
    for g, types in ((g1, [0, 2, 3, 7]), (g2, [0, 3, 2, 7])):
        nx.set_node_attributes(g, {i: {"type": t} for i, t in enumerate(types)} | {"door": {"type": -1}})
    lo, hi = ged_lower_bound(g1, g2), ged_upper_bound(g1, g2)
    exact = nx.graph_edit_distance(g1, g2, node_subst_cost=lambda x, y: float(x["type"] != y["type"]),
                                   roots=("door", "door"))
    assert lo <= exact <= hi and lo < hi
    assert graph_distance(g1, g2, timeout_s=30)[0] == exact
    d, _ = graph_distance(g1, g2, timeout_s=1e-6)
    assert exact <= d <= hi


def test_rasters_are_exact_on_the_grid():
    r = type_raster(C)
    assert (r == L + 1).sum() == 64 * 64 and (r == K + 1).sum() == 64 * 32 and (r == 0).sum() == 256 * 256 - 128 * 64
    assert (type_raster(C, 64) > 0).sum() == 32 * 16
    assert raster_iou(type_raster(A, 64), type_raster(C, 64)) == 0.75


def test_realism_by_hand():
    r = realism([A], [C.replace(id="a")])
    assert r["realism_plans"] == 1 and r["ged_mean"] == 3.0 and r["ged_timeouts"] == 0
    assert r["type_recall_pct"] == pytest.approx(200 / 3)
    assert r["type_counts"]["bathroom"] == [0.0, 1.0] and r["count_abs_error_mean"] == 1.0
    assert r["iou_pct"] == 75.0
    assert r["type_iou_pct"]["living"] == 100.0 and r["type_iou_pct"]["kitchen"] == 50.0
    assert r["type_iou_pct"]["bathroom"] == 0.0 and r["type_iou_pct"]["balcony"] is None
    # areas {20.25, 20.25} m2 against {20.25, 10.125, 10.125}: 2/3 of the mass moves 10.125 m2
    assert r["area_wasserstein_m2"] == pytest.approx(6.75)
    assert r["aspect_wasserstein"] == pytest.approx(2 / 3)       # aspects {1, 1} against {1, 2, 2}
    assert r["area_wasserstein_by_type_m2"]["living"] == 0.0


def test_realism_of_plans_against_themselves_and_with_unmatched_or_missing_plans():
    r = realism([A, C.replace(id="c"), None], [A, C.replace(id="c")])
    assert (r["ged_mean"], r["type_recall_pct"], r["area_wasserstein_m2"], r["aspect_wasserstein"], r["iou_pct"]) == \
        (0.0, 100.0, 0.0, 0.0, 100.0)
    assert realism([A.replace(id="zz")], [A])["realism_unmatched"] == 1


def test_diversity_by_hand():
    assert per_prompt([A, B_]) == (0.5, 100.0)            # half the cells agree; two sequences of two
    d, s = per_prompt([A, A, C])                           # pairs 0, 1/4, 1/4; sequences (L, K), (L, K, B)
    assert d == pytest.approx(1 / 6) and s == pytest.approx(200 / 3)
    assert per_prompt([A, None]) is None
    got = summarise([[A, B_], [A, A, C], [A]])
    assert got["prompts_measured"] == 2 and got["pairwise_dissimilarity"] == pytest.approx(1 / 3)
    assert got["distinct_sequences_pct"] == pytest.approx(250 / 3)


def test_evaluate_realism_through_the_cli(tmp_path, capsys):
    truth = write_jsonl(tmp_path / "truth.jsonl", [C.replace(id="a"), C.replace(id="b")])
    gen = write_jsonl(tmp_path / "gen.jsonl", [A, C.replace(id="b")])
    assert ergoshort_main(["evaluate", str(truth), "--realism", "--prompts", str(truth), "--json",
                           str(tmp_path / "self.json")]) == 0
    capsys.readouterr()
    own = json.loads((tmp_path / "self.json").read_text())
    assert (own["ged_mean"], own["ged_timeouts"], own["type_recall_pct"], own["area_wasserstein_m2"]) == (0, 0, 100, 0)
    assert ergoshort_main(["evaluate", str(gen), "--realism", "--prompts", str(truth), "--json", "-"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["ged_mean"] == 1.5 and got["validity"] is not None     # Table 1 and realism in one record
    assert ergoshort_main(["evaluate", str(gen), "--realism"]) == 2
    assert "--prompts" in capsys.readouterr().err


def _stand_in(path):
    """A feature network that is not Inception: mean colour per image (for the path, not a number)."""
    import torch

    class MeanColour(torch.nn.Module):
        def forward(self, x):
            return torch.cat([x.mean(dim=(2, 3)), x.std(dim=(2, 3))], 1)
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)      # TorchScript, as Inception ports ship
        torch.jit.save(torch.jit.script(MeanColour()), str(path))
    return path


def test_fid_with_a_supplied_network(tmp_path, capsys):
    from ergoshort.evaluation.fid import fid, render
    net = _stand_in(tmp_path / "net.pt")
    img = render([A], 32)
    assert img.shape == (1, 3, 32, 32) and img.min() >= 0 and img.max() <= 1
    same = [A, B_, C, A.replace(id="d")]
    assert fid(same, same, net, size=32) == pytest.approx(0, abs=1e-6)
    assert fid([A, A.replace(id="e"), B_], [C, C.replace(id="f"), B_], net, size=32) > 0
    truth = write_jsonl(tmp_path / "t.jsonl", [A, C.replace(id="c"), B_.replace(id="b")])
    assert ergoshort_main(["evaluate", str(truth), "--realism", "--prompts", str(truth), "--fid-weights", str(net),
                           "--fid-size", "32", "--json", "-"]) == 0
    assert math.isclose(json.loads(capsys.readouterr().out)["fid"], 0, abs_tol=1e-6)
    bad = tmp_path / "bad.pt"
    bad.write_text("not a network")
    assert ergoshort_main(["evaluate", str(truth), "--realism", "--prompts", str(truth), "--fid-weights",
                           str(bad)]) == 2
    assert "not a TorchScript" in capsys.readouterr().err


@pytest.mark.rplan
def test_real_plans_against_themselves(real_plans):
    r = realism(real_plans, real_plans)
    assert r["ged_mean"] == 0 and r["ged_timeouts"] == 0 and r["type_recall_pct"] == 100
    assert r["area_wasserstein_m2"] == 0 and r["aspect_wasserstein"] == 0 and r["iou_pct"] == 100


def test_distances_over_worker_processes_equal_one_process():
    from ergoshort.evaluation.realism import distances
    pairs = [(room_graph(A), room_graph(C)), (room_graph(A), room_graph(B_))] * 120
    assert distances(pairs, workers=2) == distances(pairs, workers=1) == [(3.0, False), (1.0, False)] * 120
