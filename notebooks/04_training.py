# ---
# jupyter:
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 · Training the baseline and the ergonomic model
#
# Both models are the same GPT-2 (token + position + xy-index + vertex-index embeddings),
# trained on the same plans with the same seed; only the objective differs: `ce` is plain
# cross-entropy, `ergo` is $(1-\alpha)\,CE + \alpha L_E$ (notebook 03). With `train = False`
# the curves come from the shipped models' logs (`ergoshort/pretrained/*/metrics.jsonl`, made
# by `python -m ergoshort train --preset cpu ...`); with `train = True` both are trained here.

# %% tags=["parameters"]
smoke: bool = False  # CI mode: train the tiny `smoke` preset on a small sample, figures to build/
publish: bool = False  # set by make figures: write figures/ from the prepared split
train: bool = False  # train here instead of reading the shipped models' logs
preset: str = "cpu"  # compute preset when training here: smoke, cpu or paper

# %%
import json

import matplotlib.pyplot as plt

from ergoshort.core import paths
from ergoshort.io.draw import save_figure
from ergoshort.apps.explore import plot_curves
from ergoshort.core.plan import write_jsonl
from ergoshort.apps.samples import notebook_plans
from ergoshort.training.train import make_config, read_metrics, train as run_training

FIG = paths.figure_dir(smoke, publish)
shipped = {name: paths.PRETRAINED / name for name in ("ce", "ergo")}
if smoke or train or not all((p / "metrics.jsonl").exists() for p in shipped.values()):
    preset = "smoke" if smoke else preset
    data = paths.prepared_data()
    if data is None or smoke:   # a small sample: real when RPLAN is reachable
        data = paths.BUILD / "nb04-data"
        plans, source_note = notebook_plans("train", 120, smoke, publish)
        print(source_note)
        write_jsonl(data / "train.jsonl", plans[:100])
        write_jsonl(data / "valid.jsonl", plans[100:])
    runs = {}
    for objective in ("ce", "ergo"):
        out = paths.BUILD / "nb04" / f"{preset}-{objective}"
        cfg = make_config(preset, objective=objective, data=str(data), out=str(out))
        runs[objective] = read_metrics(run_training(cfg, progress=False))
else:
    runs = {name: read_metrics(p) for name, p in shipped.items()}
for name, recs in runs.items():
    last = [r for r in recs if "val_ce" in r][-1]
    print(f"{name}: {sum('loss' in r for r in recs)} logged steps, last validation {json.dumps({k: round(v, 3) for k, v in last.items()})}")

# %% [markdown]
# ## Curves
# Cross-entropy falls alike for both; the ergonomic run's $L_E$ (over single-token
# replacements) and its $\alpha$ are what the baseline never sees (zero there).

# %%
fig = plot_curves(runs)
save_figure(fig, FIG / "training_curves.png")
plt.show()
