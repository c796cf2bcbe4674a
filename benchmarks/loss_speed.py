"""One optimiser step of the `cpu`-preset model on 32 real training plans, objective ce vs ergo,
and the loss alone vs plain cross-entropy, with where the ergonomic loss spends its time.
python benchmarks/loss_speed.py [--data data/rplan] [--device cpu|cuda] [--repeats 10] [--preset cpu]
Prints JSON."""
import argparse
import json
import statistics
import time

import torch

from ergoshort.training import loss as L
from ergoshort.training.data import PlanBatches
from ergoshort.training.model import MODEL_PRESETS, build_model
from ergoshort.core.plan import read_jsonl

ap = argparse.ArgumentParser()
ap.add_argument("--data", default="data/rplan")
ap.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
ap.add_argument("--repeats", type=int, default=10)
ap.add_argument("--preset", default="cpu")
ap.add_argument("--batch", type=int, default=32)
a = ap.parse_args()
dev = torch.device(a.device)
sync = (lambda: torch.cuda.synchronize()) if dev.type == "cuda" else (lambda: None)

plans = read_jsonl(f"{a.data}/train.jsonl", limit=a.batch * a.repeats)
batches = PlanBatches(plans, a.batch, seed=0, augmentation="none")
torch.manual_seed(0)
model = build_model(MODEL_PRESETS[a.preset]).to(dev)
opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
objectives = {"ce": L.CrossEntropyObjective(), "ergo": L.ErgonomicObjective()}


def timed(f):
    sync()
    t = time.perf_counter()
    r = f()
    sync()
    return time.perf_counter() - t, r


def step(obj, b):
    out = obj(model(**b).logits, b["input_ids"])
    opt.zero_grad()
    out.loss.backward()
    opt.step()


res = {k: [] for k in ("step_ce", "step_ergo", "loss_ce", "loss_ergo", "vbar", "distances", "softmin", "backward_ergo")}
for r in range(a.repeats + 1):                      # the first round warms up
    b = {k: v.to(dev) for k, v in batches.batch(r % batches.steps_per_epoch).items()}
    t_ce, _ = timed(lambda: step(objectives["ce"], b))
    t_er, _ = timed(lambda: step(objectives["ergo"], b))
    with torch.no_grad():
        logits = model(**b).logits
    lg = logits.detach().requires_grad_(True)
    ids = b["input_ids"]
    t_lce, _ = timed(lambda: objectives["ce"](lg, ids).loss)
    t_ler, out = timed(lambda: objectives["ergo"](lg, ids).loss)
    t_bw, _ = timed(lambda: out.backward())
    # the parts: v-bar over the replaced positions, the vertex-pair statistics, the soft minima
    pt = L.unpack(ids)
    t_vb, _ = timed(lambda: L.expected_coordinate(lg[:, :-1][pt.is_room_coord[:, 1:]], 1.0))
    t_d, (D, _) = timed(lambda: L.distance_matrix(pt, 10.0))
    t_sm, _ = timed(lambda: L.loss_from_distances(D, pt.types, 10.0))
    if r:
        for k, v in zip(res, (t_ce, t_er, t_lce, t_ler, t_vb, t_d, t_sm, t_bw)):
            res[k].append(v)
med = {k: statistics.median(v) for k, v in res.items()}
print(json.dumps({
    "step_ce_s": round(med["step_ce"], 4), "step_ergo_s": round(med["step_ergo"], 4),
    "step_ratio": round(med["step_ergo"] / med["step_ce"], 3),
    "loss_ce_s": round(med["loss_ce"], 5), "loss_ergo_s": round(med["loss_ergo"], 5),
    "loss_ratio": round(med["loss_ergo"] / med["loss_ce"], 2),
    "split_s": {"v_bar": round(med["vbar"], 5), "pair_distances": round(med["distances"], 5),
                "soft_minimum_terms": round(med["softmin"], 5), "loss_backward": round(med["backward_ergo"], 5)},
    "batch": a.batch, "preset": a.preset, "device": str(dev), "threads": torch.get_num_threads(),
}))
