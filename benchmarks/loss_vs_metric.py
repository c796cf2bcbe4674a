"""Does the loss's soft vertex distance D agree with the metric's polygon distance? For every
bathroom user (entrance, living, master, second room) and its nearest bathroom in real plans.
python benchmarks/loss_vs_metric.py [--data data/rplan] [--split valid] [--n 600]
Prints JSON."""
import argparse
import json

import numpy as np
import torch

from ergoshort.knowledge.ergonomics import BATHROOM_USERS
from ergoshort.training.loss import soft_distance
from ergoshort.core.plan import RoomType as T, read_jsonl

ap = argparse.ArgumentParser()
ap.add_argument("--data", default="data/rplan")
ap.add_argument("--split", default="valid")
ap.add_argument("--n", type=int, default=600)
a = ap.parse_args()
poly_d, soft_d = [], []
for p in read_jsonl(f"{a.data}/{a.split}.jsonl", limit=a.n):
    polys = p.room_polygons()
    baths = [j for j, r in enumerate(p.rooms) if r.type == T.BATHROOM]
    for i, r in enumerate(p.rooms):
        if r.type in BATHROOM_USERS and baths:
            j = min(baths, key=lambda j: polys[i].distance(polys[j]))
            poly_d.append(polys[i].distance(polys[j]))
            soft_d.append(float(soft_distance(torch.tensor(r.polygon, dtype=torch.float64),
                                              torch.tensor(p.rooms[j].polygon, dtype=torch.float64))))
poly_d, soft_d = np.array(poly_d), np.array(soft_d)
touch = poly_d == 0
print(json.dumps({"plans": a.n, "pairs": int(len(poly_d)), "touching_pct": round(100 * touch.mean(), 1),
                  "touching_D_median": round(float(np.median(soft_d[touch])), 3),
                  "touching_D_below_1_pct": round(100 * float((soft_d[touch] < 1).mean()), 1),
                  "apart_D_median": round(float(np.median(soft_d[~touch])), 2),
                  "apart_polygon_median": round(float(np.median(poly_d[~touch])), 2), "units": "grid"}))
